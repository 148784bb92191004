//! A model for a skeleton other than Bandai's, trained end to end in seconds: the 31-joint
//! CMU skeleton, from a folder whose names carry no take numbers and a folder of validation
//! clips beside it. The losses are finite and fall, the model file reads back, and it makes
//! an in-between that meets its keys.

use motionenc_core::formats::bvh;
use motionenc_core::model::{inbetween, GeneratorKind, Method, PoseModel, Rate};
use motionenc_train::data::{Dataset, Selection, Windowing};
use motionenc_train::train::{train_generator, train_vae, TrainConfig};
use motionenc_train::{assemble, training_record, TrainReport};

#[test]
fn a_tiny_model_of_the_cmu_skeleton_trains_reads_back_and_makes_in_betweens() {
    let cmu = motionenc_testdata::workspace_root().join("examples/data/cmu-131_01.bvh");
    let (data, valid) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    std::fs::copy(&cmu, data.path().join("131_01.bvh")).unwrap();
    std::fs::copy(&cmu, valid.path().join("131_01-held.bvh")).unwrap();
    let selection = Selection {
        valid_dirs: vec![valid.path().to_path_buf()],
        ..Selection::default()
    };
    let windowing = Windowing {
        subsample: 4,
        gaps: vec![10, 20],
        ..Windowing::default()
    };
    let dataset = Dataset::load(&[data.path().to_path_buf()], windowing, &selection).unwrap();
    assert_eq!((dataset.train.len(), dataset.valid.len()), (1, 1));
    assert_eq!(dataset.layout.skeleton.len(), 31);
    let (mean, std) = dataset.normalisation();
    let config = |epochs| TrainConfig {
        latent: 4,
        hidden: 32,
        epochs,
        batch: 64,
        seed: 1,
        ..TrainConfig::default()
    };
    let (_, first) = train_vae(&dataset, &mean, &std, &config(1), None, false).unwrap();
    let (vae, last) = train_vae(&dataset, &mean, &std, &config(6), None, false).unwrap();
    assert!(last.valid_loss.is_finite() && first.valid_loss.is_finite());
    assert!(
        last.valid_loss < first.valid_loss,
        "vae: {} after 6 epochs against {} after 1",
        last.valid_loss,
        first.valid_loss
    );
    let kind = GeneratorKind::Bezier4;
    let generator = |epochs| {
        train_generator(
            &dataset,
            &vae,
            &mean,
            &std,
            kind,
            &config(epochs),
            None,
            false,
        )
        .unwrap()
    };
    let (_, g_first) = generator(1);
    let (net, g_last) = generator(4);
    assert!(g_last.valid_loss.is_finite());
    assert!(
        g_last.valid_loss < g_first.valid_loss,
        "bezier4: {} after 4 epochs against {} after 1",
        g_last.valid_loss,
        g_first.valid_loss
    );

    let report = TrainReport {
        vae: last,
        generators: vec![(kind, g_last)],
    };
    let record = training_record(&dataset, &config(6), &report);
    let built = assemble(
        &dataset,
        mean,
        std,
        &config(6),
        &vae,
        &[(kind, net)],
        record,
    );
    let path = data.path().join("cmu.safetensors");
    std::fs::write(&path, built.to_bytes().unwrap()).unwrap();
    let model = PoseModel::load(&path).unwrap();
    assert!(model.has_generator(kind));

    let clip = bvh::read(&cmu).unwrap();
    let (from, to) = (100, 160);
    let times = Rate::Clip.times(&clip, from, to).unwrap();
    let made = inbetween(&model, &clip, from, to, Method::Bezier, times, None).unwrap();
    assert_eq!(made.frames(), to - from + 1);
    let at = |c: &motionenc_core::Clip, f: usize| {
        c.skeleton()
            .world_positions(c.rotations(f), c.translations(f))
    };
    for (f, key) in [(0, from), (made.frames() - 1, to)] {
        let worst = farthest(&at(&made, f), &at(&clip, key));
        assert!(worst < 0.01, "frame {f} is {worst} off its key");
    }
    assert!(at(&made, 30).iter().all(|p| p.is_finite()));
}

/// The largest distance between corresponding joints of two position lists.
fn farthest(a: &[glam::DVec3], b: &[glam::DVec3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max)
}

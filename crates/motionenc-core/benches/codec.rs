//! Speed of the joint-space codec on a real clip (the bundled Bandai-Namco clip, 22 joints,
//! 30 fps): encoding (fit, quantise, write, measure) and decoding a `.mcurve` file's curves
//! into poses, in frames per second.
//!
//! `cargo bench -p motionenc-core --bench codec`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motionenc_core::encode::{encode, EncodeSpec, WindowsSpec};
use motionenc_core::formats::bvh;
use motionenc_core::Mcurve;
use motionenc_core::{Sampler, Timeline};

fn clip() -> motionenc_core::Clip {
    let path = motionenc_testdata::bundled_bvhs()
        .into_iter()
        .find(|p| p.to_string_lossy().contains("bandai"))
        .expect("the bundled Bandai clip");
    bvh::read(&path).expect("a readable clip")
}

fn bench(c: &mut Criterion) {
    let clip = clip();
    let spec = EncodeSpec::windows(WindowsSpec::default());
    let mut group = c.benchmark_group("codec");
    group.throughput(Throughput::Elements(clip.frames() as u64));
    group.bench_function("encode bezier-4", |b| {
        b.iter(|| encode(&clip, &spec).expect("encodes"));
    });
    let encoded = encode(&clip, &spec).expect("encodes");
    group.bench_function("read .mcurve", |b| {
        b.iter(|| Mcurve::from_bytes(&encoded.bytes).expect("reads"));
    });
    let (start, _) = clip.timeline().span();
    let at_120 = Timeline::at_rate(start, clip.timeline().duration(), 120.0).expect("a rate");
    group.throughput(Throughput::Elements(at_120.len() as u64));
    // From the file's bytes, as a reader decodes (the read alone is the bench above).
    group.bench_function("decode at 120 fps", |b| {
        b.iter(|| {
            let sampler = Sampler::from_bytes(&encoded.bytes).expect("opens");
            sampler.clip(&at_120).expect("decodes")
        });
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

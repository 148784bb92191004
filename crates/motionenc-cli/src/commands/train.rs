//! `motionenc train vae|generator`: trains the pose VAE, then the curve generators on top of
//! it, with burn on the CPU, or a GPU with the `gpu` feature (only in builds with the `train`
//! feature).

use std::path::PathBuf;

use anyhow::Context;
use motionenc_core::model::{GeneratorKind, PoseModel};
use motionenc_train::data::{Dataset, Selection, Windowing};
use motionenc_train::nets::{GeneratorNet, VaeNet};
use motionenc_train::train::{train_generator, train_vae, TrainConfig};
use motionenc_train::{assemble, training_record, with_generators, TrainReport};

/// What to train.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// The pose VAE (writes a model without generators).
    Vae,
    /// The curve generators, on the VAE of an existing model (`--vae`, default `-o`).
    Generator,
}

/// Arguments of `motionenc train`.
#[derive(clap::Args)]
#[command(after_help = motionenc_train::backend::BACKEND)]
pub struct TrainArgs {
    /// vae or generator.
    pub stage: Stage,
    /// Folders of clips (BVH, glTF, FBX) of one skeleton. Takes numbered ..0 (Bandai names)
    /// are held out for validation, unless `--valid` or `--valid-fraction` says otherwise.
    #[arg(long, num_args = 1.., required = true)]
    pub data: Vec<PathBuf>,
    /// The model file to write.
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// The model whose VAE the generators learn through (default: the output file).
    #[arg(long)]
    pub vae: Option<PathBuf>,
    /// Generators to train (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "bezier4,sine3,sine6")]
    pub generators: Vec<String>,
    #[arg(long, default_value_t = 20)]
    pub epochs: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 32)]
    pub latent: usize,
    #[arg(long, default_value_t = 256)]
    pub hidden: usize,
    /// Weight of the KL term (the VAE's, or the generators' with `generator`).
    #[arg(long, default_value_t = 1e-4)]
    pub kl_weight: f64,
    /// Weight of the generators' joint-position term (their error in joint positions, as
    /// MPJPE scores it, relative to the straight line's), beside their latent and feature terms.
    #[arg(long, default_value_t = 1.0)]
    pub position_weight: f64,
    /// Frames per batch (the generators take a quarter as many windows).
    #[arg(long, default_value_t = 256)]
    pub batch: usize,
    #[arg(long, default_value_t = 1e-3)]
    pub lr: f64,
    /// Keep every K-th frame of the clips.
    #[arg(long, default_value_t = 1)]
    pub subsample: usize,
    /// Gaps (frames between the keys, after `--subsample`) the generators learn from
    /// (comma-separated); generators are told the gap, so they serve the whole range.
    #[arg(long, value_delimiter = ',', default_value = "10,20,30,45,60")]
    pub gaps: Vec<usize>,
    /// Use only the first N clips (sorted by path).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Styles held out for validation besides every tenth take (comma-separated; the style
    /// is the second-to-last field of a name like `dataset-1_bow_sad_001.bvh`).
    #[arg(long, value_delimiter = ',')]
    pub valid_styles: Vec<String>,
    /// Folders of validation clips: every clip of `--data` then trains (for folders whose
    /// names carry no take numbers, such as CMU's or your own).
    #[arg(long, num_args = 1..)]
    pub valid: Vec<PathBuf>,
    /// Hold out this fraction of the `--data` clips for validation (0 to 1, e.g. 0.2), chosen
    /// by a hash of their file names and `--seed` (give `vae` and `generator` the same),
    /// instead of the take rule.
    #[arg(long, conflicts_with = "valid")]
    pub valid_fraction: Option<f64>,
    /// Add every training clip's left/right mirror image (joint pairs by name: `_L`/`_R`,
    /// `Left`/`Right`).
    #[arg(long)]
    pub mirror: bool,
    /// Use each `--data` folder's training clips this many times an epoch (comma-separated,
    /// one count per folder in order; missing counts are 1), so a small set of varied motion
    /// beside a large one counts; validation clips are used once.
    #[arg(long, value_delimiter = ',')]
    pub repeat: Vec<usize>,
    /// Train the VAE without the linear paths beside its networks (the paper's VAE). With
    /// them (the default) training starts from the principal axes of the training poses,
    /// which reconstruct motion unlike the training data far better.
    #[arg(long)]
    pub no_linear_path: bool,
    /// Checkpoint folder, resumed when it exists (default: `<output>.ckpt`).
    #[arg(long)]
    pub checkpoint: Option<PathBuf>,
}

/// Runs `motionenc train`.
pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    crate::gaps::check("--gaps", &args.gaps)?;
    let windowing = Windowing {
        subsample: args.subsample.max(1),
        gaps: args.gaps.clone(),
        ..Windowing::default()
    };
    let checkpoint = args
        .checkpoint
        .clone()
        .unwrap_or_else(|| args.output.with_extension("ckpt"));
    let mut config = TrainConfig {
        latent: args.latent,
        hidden: args.hidden,
        kl_weight: args.kl_weight,
        generator_kl_weight: args.kl_weight,
        position_weight: args.position_weight,
        epochs: args.epochs,
        batch: args.batch,
        learning_rate: args.lr,
        seed: args.seed,
        linear_path: !args.no_linear_path,
    };
    anyhow::ensure!(
        args.repeat.len() <= args.data.len() && !args.repeat.contains(&0),
        "--repeat {}: one count of at least 1 per --data folder ({} given)",
        args.repeat
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(","),
        args.data.len()
    );
    let selection = Selection {
        limit: args.limit,
        valid_styles: args.valid_styles.clone(),
        mirror: args.mirror,
        repeat: args.repeat.clone(),
        valid_dirs: args.valid.clone(),
        valid_fraction: args.valid_fraction,
        split_seed: args.seed,
    };
    let data_record = serde_json::json!({
        "folders": args.data.iter().map(|d| d.display().to_string()).collect::<Vec<_>>(),
        "valid_styles": &args.valid_styles,
        "mirror": args.mirror,
        "repeat": &args.repeat,
        "valid": args.valid.iter().map(|d| d.display().to_string()).collect::<Vec<_>>(),
        "valid_fraction": args.valid_fraction,
        "split": selection.describe_split(),
    });
    eprintln!("{}", selection.describe_split());
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    match args.stage {
        Stage::Vae => {
            let data = Dataset::load(&args.data, windowing, &selection)?;
            eprintln!(
                "{} training clips, {} validation clips, {} features per frame",
                data.train.len(),
                data.valid.len(),
                data.dims()
            );
            let (mean, std) = data.normalisation();
            let (vae, stats) = train_vae(&data, &mean, &std, &config, Some(&checkpoint), progress)?;
            eprintln!(
                "vae: {} steps in {:.1} s ({:.2} ms/step), validation reconstruction MSE {:.5}",
                stats.steps,
                stats.seconds,
                1e3 * stats.seconds / stats.steps.max(1) as f64,
                stats.valid_loss
            );
            let report = TrainReport {
                vae: stats,
                generators: Vec::new(),
            };
            let mut record = training_record(&data, &config, &report);
            record.insert("data".into(), data_record);
            let model = assemble(&data, mean, std, &config, &vae, &[], record);
            write(&model, &args.output)
        }
        Stage::Generator => {
            let vae_path = args.vae.clone().unwrap_or_else(|| args.output.clone());
            let base = PoseModel::load(&vae_path)
                .with_context(|| format!("cannot read the VAE model {}", vae_path.display()))?;
            config.latent = base.info.latent;
            config.kl_weight = base.info.kl_weight;
            let data =
                Dataset::load_with_layout(&args.data, base.layout.clone(), windowing, &selection)?;
            let vae = VaeNet::from_model(&base, &motionenc_train::backend::device()?);
            let kinds = args
                .generators
                .iter()
                .map(|s| s.parse::<GeneratorKind>())
                .collect::<Result<Vec<_>, _>>()?;
            let mut training = base.info.training.clone();
            let mut generators: Vec<(GeneratorKind, GeneratorNet)> = Vec::new();
            for kind in kinds {
                let (g, stats) = train_generator(
                    &data,
                    &vae,
                    base.mean(),
                    base.std(),
                    kind,
                    &config,
                    Some(&checkpoint),
                    progress,
                )?;
                eprintln!(
                    "{kind}: {} steps in {:.1} s, validation loss {:.5}",
                    stats.steps, stats.seconds, stats.valid_loss
                );
                training.insert(
                    format!("generator_{kind}"),
                    serde_json::json!({
                        "config": &config, "stats": stats, "data": &data_record,
                    }),
                );
                generators.push((kind, g));
            }
            write(&with_generators(&base, &generators, training), &args.output)
        }
    }
}

fn write(model: &PoseModel, path: &std::path::Path) -> anyhow::Result<()> {
    let bytes = model.to_bytes()?;
    crate::output::write_file(path, &[], |w| Ok(w.write_all(&bytes)?))?;
    eprintln!("wrote {} ({} bytes)", path.display(), bytes.len());
    Ok(())
}

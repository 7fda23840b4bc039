//! `mcmot export-trackeval`: a dataset split and a prediction directory (the inputs of `mcmot
//! eval`) as TrackEval's MOTChallenge folders, one sequence per camera (see
//! [`crate::eval::trackeval_export`]), and the TrackEval settings that score them.
use crate::cli::dataset_args::DatasetArgs;
use crate::eval::dataset_eval::read_predictions;
use crate::eval::trackeval_export::{export_trackeval, ExportNames};
use anyhow::Result;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ExportTrackevalArgs {
    #[command(flatten)]
    pub dataset: DatasetArgs,
    /// Prediction directory: tracks_bev.csv and optionally mot/<camera>.txt.
    #[arg(long)]
    pub pred: PathBuf,
    /// The new folder to write: gt/, trackers/ and the seqmap under gt/seqmaps/.
    #[arg(long)]
    pub out: PathBuf,
    /// TrackEval's BENCHMARK name.
    #[arg(long, default_value = "MCMOT")]
    pub benchmark: String,
    /// The tracker's folder name under trackers/.
    #[arg(long, default_value = "mcmot")]
    pub tracker: String,
}

pub fn run(args: ExportTrackevalArgs) -> Result<()> {
    let dataset = args.dataset.open()?;
    let predictions = read_predictions(&args.pred, &dataset)?;
    let names = ExportNames {
        benchmark: args.benchmark,
        split: format!("{:?}", args.dataset.split).to_lowercase(),
        tracker: args.tracker,
    };
    let export = export_trackeval(
        &dataset,
        args.dataset.split,
        &predictions,
        &args.out,
        &names,
    )?;
    println!(
        "wrote {} sequences ({}) of {} frames into {}",
        export.sequences.len(),
        export.sequences.join(", "),
        export.frames,
        args.out.display()
    );
    println!(
        "TrackEval (MotChallenge2DBox): GT_FOLDER={} TRACKERS_FOLDER={} BENCHMARK={} \
         SPLIT_TO_EVAL={} TRACKERS_TO_EVAL={} DO_PREPROC=False",
        export.gt_folder.display(),
        export.trackers_folder.display(),
        names.benchmark,
        names.split,
        names.tracker
    );
    Ok(())
}

//! `mcmot inspect`: what a dataset holds — frames, cameras, people, boxes, 3D targets.
use crate::dataset::Dataset;
use anyhow::Result;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct InspectArgs {
    /// Dataset root in the WILDTRACK layout.
    pub dataset: PathBuf,
    /// Scene config; defaults to the dataset's own scene.toml.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize, Debug, Default)]
pub struct Summary {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
}

impl Summary {
    fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let values: Vec<f64> = values.into_iter().collect();
        if values.is_empty() {
            return Self::default();
        }
        Self {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

#[derive(Serialize, Debug)]
pub struct Inspection {
    pub frames: usize,
    pub cameras: Vec<String>,
    pub identities: usize,
    pub persons_per_frame: Summary,
    pub visible_boxes: BTreeMap<String, usize>,
    pub target_height: Summary,
    pub target_radius: Summary,
    pub area: crate::dataset::Area,
}

pub fn inspect(dataset: &Dataset) -> Inspection {
    let identities: BTreeSet<i64> = dataset
        .frames
        .iter()
        .flat_map(|f| f.persons.iter().map(|p| p.person_id))
        .collect();
    let visible_boxes = dataset
        .cameras
        .iter()
        .enumerate()
        .map(|(i, cam)| {
            let count = dataset
                .frames
                .iter()
                .flat_map(|f| &f.persons)
                .filter(|p| p.views[i].is_some())
                .count();
            (cam.name.clone(), count)
        })
        .collect();
    let targets: Vec<_> = dataset
        .frames
        .iter()
        .flat_map(|f| dataset.targets(f))
        .map(|(_, c)| c)
        .collect();
    Inspection {
        frames: dataset.frames.len(),
        cameras: dataset.cameras.iter().map(|c| c.name.clone()).collect(),
        identities: identities.len(),
        persons_per_frame: Summary::of(dataset.frames.iter().map(|f| f.persons.len() as f64)),
        visible_boxes,
        target_height: Summary::of(targets.iter().map(|c| c.height)),
        target_radius: Summary::of(targets.iter().map(|c| c.radius)),
        area: dataset.scene.area,
    }
}

pub fn run(args: InspectArgs) -> Result<()> {
    let dataset = Dataset::open(&args.dataset, args.scene.as_deref())?;
    let report = inspect(&dataset);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    let first_last = match (dataset.frames.first(), dataset.frames.last()) {
        (Some(a), Some(b)) => format!(" ({}..{})", a.frame, b.frame),
        _ => String::new(),
    };
    println!("dataset      {}", dataset.root.display());
    println!("scene        {}", dataset.scene.name);
    println!("frames       {}{first_last}", report.frames);
    println!(
        "cameras      {} ({}x{})",
        report.cameras.join(" "),
        dataset.scene.image_width,
        dataset.scene.image_height
    );
    println!("identities   {}", report.identities);
    let p = &report.persons_per_frame;
    println!(
        "per frame    mean {:.1}  min {}  max {}",
        p.mean, p.min, p.max
    );
    let boxes: Vec<String> = report
        .visible_boxes
        .iter()
        .map(|(c, n)| format!("{c}:{n}"))
        .collect();
    println!("boxes        {}", boxes.join("  "));
    for (name, s) in [
        ("height", &report.target_height),
        ("radius", &report.target_radius),
    ] {
        println!(
            "target {name} mean {:.3} m  min {:.3}  max {:.3}",
            s.mean, s.min, s.max
        );
    }
    let a = &report.area;
    println!(
        "area         x [{}, {}] m, y [{}, {}] m",
        a.xmin, a.xmax, a.ymin, a.ymax
    );
    Ok(())
}

//! Renders a whole synthetic dataset: simulate the crowd once, then render and annotate the
//! frames in parallel (each frame depends only on its own snapshot, so the output does not
//! depend on the thread count).
use super::background::{Backdrop, Background};
use super::person::Person;
use super::render::{annotated_box, render_view};
use super::walkers::Crowd;
use super::SynthConfig;
use crate::dataset::{Area, DatasetWriter, PersonAnnotation, SceneConfig};
use crate::geometry::Camera;
use crate::perturb::photometric::Photometric;
use anyhow::{bail, Context, Result};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Separates the backdrop's random stream from the crowd's, so changing one leaves the other.
const BACKDROP_STREAM: u64 = 0x6261_636b_6472_6f70;

/// Everyone present at one rendered frame.
#[derive(Debug, Clone)]
pub struct SynthFrame {
    /// The dataset frame number.
    pub frame: u32,
    pub people: Vec<Person>,
}

/// The crowd at every frame to render.
pub fn simulate(area: &Area, config: &SynthConfig) -> Vec<SynthFrame> {
    let mut crowd = Crowd::new(*area, config.people, config.seed);
    (0..config.frames)
        .map(|index| {
            if index > 0 {
                crowd.advance(config.frame_interval);
            }
            let mut people = crowd.people();
            if config.domain.restyles_people() {
                for person in &mut people {
                    person.appearance =
                        config
                            .domain
                            .style(config.seed, person.id, person.appearance);
                }
            }
            SynthFrame {
                frame: config.frame_number(index),
                people,
            }
        })
        .collect()
}

/// The site's `index`-th look for this seed (the first is the seed's only one by default).
pub fn backdrop(config: &SynthConfig, index: usize) -> Backdrop {
    let stream = BACKDROP_STREAM.wrapping_add((index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut backdrop = Backdrop::sample(&mut ChaCha8Rng::seed_from_u64(config.seed ^ stream));
    backdrop.light = config.domain.light(config.seed, index);
    backdrop
}

/// Writes the dataset for `scene` to `out`, with `cameras` already at the rendered size,
/// using `threads` workers; `on_frame` is called after each finished frame.
/// Returns the simulated ground truth.
pub fn generate(
    scene: &SceneConfig,
    cameras: &[Camera],
    out: &Path,
    config: &SynthConfig,
    threads: usize,
    on_frame: &(dyn Fn() + Sync),
) -> Result<Vec<SynthFrame>> {
    config.validate()?;
    let frames = simulate(&scene.area, config);
    render_frames(scene, cameras, out, config, &frames, threads, on_frame)?;
    Ok(frames)
}

/// Writes `frames` (people placed by the caller, e.g. a scripted crossing, or `simulate`'s
/// crowd) as the dataset for `scene`, rendered with `config`'s size, site and colours.
pub fn render_frames(
    scene: &SceneConfig,
    cameras: &[Camera],
    out: &Path,
    config: &SynthConfig,
    frames: &[SynthFrame],
    threads: usize,
    on_frame: &(dyn Fn() + Sync),
) -> Result<()> {
    config.validate()?;
    if cameras.len() != scene.cameras.len() {
        bail!(
            "{} cameras given for a scene of {}",
            cameras.len(),
            scene.cameras.len()
        );
    }
    if let Some(camera) = cameras
        .iter()
        .find(|c| (c.width, c.height) != (config.width, config.height))
    {
        bail!(
            "camera {} is {}x{}, not the rendered size {}x{}",
            camera.name,
            camera.width,
            camera.height,
            config.width,
            config.height
        );
    }
    let writer = DatasetWriter::create(out, scene, cameras)?;
    let responses: Vec<_> = (0..cameras.len())
        .map(|camera| config.domain.camera_response(config.seed, camera))
        .collect();
    let looks = config.backdrop_index(frames.len().saturating_sub(1)) + 1;
    let backgrounds = parallel_map(looks * cameras.len(), threads, |i| {
        let (look, camera) = (i / cameras.len(), i % cameras.len());
        Ok(backdrop(config, look).render(&cameras[camera], &scene.area))
    })?;
    parallel_map(frames.len(), threads, |i| {
        let look = config.backdrop_index(i) * cameras.len();
        let backgrounds = &backgrounds[look..look + cameras.len()];
        write_frame(
            &writer,
            scene,
            cameras,
            backgrounds,
            &responses,
            &frames[i],
            config,
        )?;
        on_frame();
        Ok(())
    })?;
    Ok(())
}

/// Renders every camera of one frame, writes the PNGs and the annotation of the people
/// standing in the area.
fn write_frame(
    writer: &DatasetWriter,
    scene: &SceneConfig,
    cameras: &[Camera],
    backgrounds: &[Background],
    responses: &[Photometric],
    frame: &SynthFrame,
    config: &SynthConfig,
) -> Result<()> {
    let mut views = vec![Vec::with_capacity(cameras.len()); frame.people.len()];
    for (index, ((camera, background), response)) in
        cameras.iter().zip(backgrounds).zip(responses).enumerate()
    {
        let render = render_view(camera, background, &frame.people);
        for ((person, visibility), person_views) in
            frame.people.iter().zip(&render.visibility).zip(&mut views)
        {
            person_views.push(annotated_box(
                camera,
                &person.cylinder,
                visibility,
                config.min_visible_silhouette,
            ));
        }
        let image = if response.is_identity() {
            render.image
        } else {
            // A response has no noise: the stream it would draw from is never used.
            response.apply(&render.image, &mut ChaCha8Rng::seed_from_u64(0))?
        };
        write_png(&writer.image_path(frame.frame, index), &image)?;
    }
    let persons: Vec<PersonAnnotation> = frame
        .people
        .iter()
        .zip(views)
        .filter_map(|(person, views)| {
            // People on their way in or out, outside the area, are seen but not annotated;
            // nor is anyone no camera sees, as in WILDTRACK and MultiviewX.
            let position_id = scene
                .grid
                .to_position_id(person.cylinder.x, person.cylinder.y)?;
            let seen = views.iter().any(Option::is_some);
            (seen && scene.area.contains(person.cylinder.x, person.cylinder.y)).then_some(
                PersonAnnotation {
                    person_id: person.id,
                    position_id,
                    views,
                },
            )
        })
        .collect();
    writer.write_annotation(frame.frame, &persons)
}

/// PNG at the encoder's default compression: a third smaller than `Fast`, and encoding
/// still leaves 400 frames × 7 cameras well under a minute.
fn write_png(path: &Path, image: &image::RgbImage) -> Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let encoder = PngEncoder::new_with_quality(
        std::io::BufWriter::new(file),
        CompressionType::Default,
        FilterType::Adaptive,
    );
    image
        .write_with_encoder(encoder)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// `job(0..n)` on `threads` workers taking indices in turn; results in index order, or the
/// first error.
fn parallel_map<T: Send>(
    n: usize,
    threads: usize,
    job: impl Fn(usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<T>>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, n.max(1)) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let result = job(i);
                let failed = result.is_err();
                results
                    .lock()
                    .expect("no worker panics while holding the lock")[i] = Some(result);
                if failed {
                    // Stop handing out work; the error is reported below.
                    next.store(n, Ordering::Relaxed);
                }
            });
        }
    });
    let results = results.into_inner().expect("workers have finished");
    // Unrun indices exist only after an error, which `?` then returns (the first by index).
    let mut values = Vec::with_capacity(n);
    for result in results.into_iter().flatten() {
        values.push(result?);
    }
    Ok(values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parallel_map_keeps_index_order() {
        let squares = parallel_map(50, 3, |i| Ok(i * i)).unwrap();
        assert_eq!(squares, (0..50).map(|i| i * i).collect::<Vec<_>>());
    }

    #[test]
    fn parallel_map_reports_a_failing_job() {
        let result = parallel_map(50, 2, |i| {
            if i == 7 {
                bail!("job {i} failed")
            } else {
                Ok(i)
            }
        });
        assert_eq!(result.unwrap_err().to_string(), "job 7 failed");
    }
}

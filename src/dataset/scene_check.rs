//! Whether a scene config fits the calibration and the images it is used with. A scene of
//! the wrong size or units projects every person off the images, and the tracker then
//! finds no one without saying why; these checks say what differs and what to do instead.
use super::SceneConfig;
use crate::geometry::Camera;
use anyhow::{bail, Context, Result};
use std::ops::RangeInclusive;
use std::path::Path;

/// Heights above the ground (metres) at which a site's cameras stand. A calibration read in
/// the wrong units puts them 100 times lower or higher: centimetres read as metres lift a
/// 1.5 m camera to 150 m, metres read as centimetres lower a 10 m one to 0.1 m.
pub const CAMERA_HEIGHTS_M: RangeInclusive<f64> = 0.3..=100.0;

/// What to do when a scene does not fit a dataset.
const USE_OWN_SCENE: &str = "use the scene the data was made with (leave out --scene to use \
                             the dataset's own scene.toml)";

fn scene_name(scene: &SceneConfig) -> String {
    match &scene.source {
        Some(file) => format!("scene `{}` ({})", scene.name, file.display()),
        None => format!("scene `{}`", scene.name),
    }
}

/// `camera` (as `SceneConfig::load_cameras` made it from `calibration`) stands where a camera
/// does, and its principal point lies in the scene's image: else the calibration is in other
/// units, or for another image size, than the scene says.
pub fn check_calibration(scene: &SceneConfig, camera: &Camera, calibration: &Path) -> Result<()> {
    let height = camera.center().z.abs();
    if !CAMERA_HEIGHTS_M.contains(&height) {
        bail!(
            "{}: camera {} stands {height:.3} m above the ground in {} with the scene's \
             metres_per_unit {}, outside {:?} m: the calibration is in other units than the \
             scene says; {USE_OWN_SCENE}, or set metres_per_unit to the calibration's units",
            scene_name(scene),
            camera.name,
            calibration.display(),
            scene.metres_per_unit,
            CAMERA_HEIGHTS_M
        );
    }
    let (cx, cy) = (camera.k[(0, 2)], camera.k[(1, 2)]);
    let (width, height) = (f64::from(scene.image_width), f64::from(scene.image_height));
    if !((0.0..=width).contains(&cx) && (0.0..=height).contains(&cy)) {
        bail!(
            "{}: camera {}'s principal point ({cx:.0}, {cy:.0}) in {} lies outside the scene's \
             {}x{} image: the calibration is for another image size; {USE_OWN_SCENE}, or set \
             image_width/image_height to the calibration's",
            scene_name(scene),
            camera.name,
            calibration.display(),
            scene.image_width,
            scene.image_height
        );
    }
    Ok(())
}

/// A dataset's image (`image`, of camera `camera`) has the size `scene` is calibrated for.
pub fn check_image_size(scene: &SceneConfig, camera: &str, image: &Path) -> Result<()> {
    let (width, height) = image::image_dimensions(image)
        .with_context(|| format!("cannot read the size of {}", image.display()))?;
    if (width, height) != (scene.image_width, scene.image_height) {
        bail!(
            "{}: camera {camera}'s images are {width}x{height} ({}), the scene is calibrated \
             for {}x{}; {USE_OWN_SCENE}",
            scene_name(scene),
            image.display(),
            scene.image_width,
            scene.image_height
        );
    }
    Ok(())
}

/// `scene`, given for a dataset that describes itself with `own`, agrees with it on the
/// image size and the calibration's units.
pub fn check_against_own(scene: &SceneConfig, own: &SceneConfig) -> Result<()> {
    let size = |s: &SceneConfig| (s.image_width, s.image_height);
    if size(scene) != size(own) || scene.metres_per_unit != own.metres_per_unit {
        bail!(
            "{}: {}x{} images with metres_per_unit {}, but the dataset's own {} says {}x{} \
             with metres_per_unit {}; {USE_OWN_SCENE}",
            scene_name(scene),
            scene.image_width,
            scene.image_height,
            scene.metres_per_unit,
            scene_name(own),
            own.image_width,
            own.image_height,
            own.metres_per_unit
        );
    }
    Ok(())
}

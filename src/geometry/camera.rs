//! A calibrated pinhole camera with OpenCV's distortion model: x ~ K [R | t] X.
use nalgebra::{Matrix3, Point2, Point3, Rotation3, Vector3};

/// Points closer than this to the image plane (camera-frame z, metres) count as behind it.
const MIN_DEPTH: f64 = 1e-6;
/// Fixed-point iterations for undistortion; OpenCV's default of 5 is too few for 1e-6 accuracy,
/// and points far from the centre of a strong lens converge slowly.
const UNDISTORT_ITERATIONS: usize = 200;
/// Undistortion stops once an iteration moves the point less than this (normalized units).
const UNDISTORT_TOLERANCE: f64 = 1e-15;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeometryError {
    #[error("camera `{camera}`: field `{field}` is not finite")]
    NonFinite { camera: String, field: &'static str },
    #[error(
        "camera `{camera}`: field `K` is not invertible (fx, fy must be non-zero and K[2,2] = 1)"
    )]
    SingularIntrinsics { camera: String },
    #[error("camera `{camera}`: field `{field}` must be positive, got {value}")]
    BadImageSize {
        camera: String,
        field: &'static str,
        value: u32,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub name: String,
    pub k: Matrix3<f64>,
    /// OpenCV order: k1, k2, p1, p2, k3.
    pub distortion: [f64; 5],
    /// Rodrigues vector of the world-to-camera rotation.
    pub rvec: Vector3<f64>,
    /// World-to-camera translation, metres.
    pub tvec: Vector3<f64>,
    pub width: u32,
    pub height: u32,
    /// The world frame is left-handed (MultiviewX, rendered in Unity): its cameras look along
    /// their −z, so [R | t] is negated to make depth positive in front. Projection is unchanged.
    pub left_handed_world: bool,
    rotation: Matrix3<f64>,
    translation: Vector3<f64>,
    k_inv: Matrix3<f64>,
}

impl Camera {
    /// Validates every number: a camera that exists is always usable for projection.
    pub fn new(
        name: impl Into<String>,
        k: Matrix3<f64>,
        distortion: [f64; 5],
        rvec: Vector3<f64>,
        tvec: Vector3<f64>,
        width: u32,
        height: u32,
    ) -> Result<Self, GeometryError> {
        let name = name.into();
        let non_finite = |field| GeometryError::NonFinite {
            camera: name.clone(),
            field,
        };
        if !k.iter().all(|v| v.is_finite()) {
            return Err(non_finite("K"));
        }
        if !distortion.iter().all(|v| v.is_finite()) {
            return Err(non_finite("distortion"));
        }
        if !rvec.iter().all(|v| v.is_finite()) {
            return Err(non_finite("rvec"));
        }
        if !tvec.iter().all(|v| v.is_finite()) {
            return Err(non_finite("tvec"));
        }
        for (field, value) in [("width", width), ("height", height)] {
            if value == 0 {
                return Err(GeometryError::BadImageSize {
                    camera: name,
                    field,
                    value,
                });
            }
        }
        let singular = k[(0, 0)].abs() < 1e-9
            || k[(1, 1)].abs() < 1e-9
            || (k[(2, 2)] - 1.0).abs() > 1e-9
            || k[(2, 0)] != 0.0
            || k[(2, 1)] != 0.0;
        let k_inv = match k.try_inverse() {
            Some(inv) if !singular => inv,
            _ => return Err(GeometryError::SingularIntrinsics { camera: name }),
        };
        let rotation = *Rotation3::new(rvec).matrix();
        Ok(Self {
            name,
            k,
            distortion,
            rvec,
            tvec,
            width,
            height,
            left_handed_world: false,
            rotation,
            translation: tvec,
            k_inv,
        })
    }

    /// The same calibration read in a left-handed world frame (see `left_handed_world`).
    pub fn in_left_handed_world(mut self) -> Self {
        if !self.left_handed_world {
            self.left_handed_world = true;
            self.rotation = -self.rotation;
            self.translation = -self.translation;
        }
        self
    }

    /// World-to-camera rotation (a reflection for a left-handed world).
    pub fn rotation(&self) -> &Matrix3<f64> {
        &self.rotation
    }

    /// The camera centre in world coordinates: C = -Rᵀ t.
    pub fn center(&self) -> Point3<f64> {
        Point3::from(-(self.rotation.transpose() * self.translation))
    }

    pub fn to_camera_frame(&self, world: &Point3<f64>) -> Vector3<f64> {
        self.rotation * world.coords + self.translation
    }

    /// Projects a world point to pixels with distortion, as `cv2.projectPoints`;
    /// `None` for points behind the camera.
    pub fn project(&self, world: &Point3<f64>) -> Option<Point2<f64>> {
        let c = self.to_camera_frame(world);
        if c.z <= MIN_DEPTH {
            return None;
        }
        let (x, y) = self.distort(c.x / c.z, c.y / c.z);
        let p = self.k * Vector3::new(x, y, 1.0);
        Some(Point2::new(p.x, p.y))
    }

    fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = self.distortion;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        (
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    /// Normalized undistorted image coordinates of a pixel (inverse of `project`'s lens step).
    pub fn undistort(&self, pixel: &Point2<f64>) -> (f64, f64) {
        let n = self.k_inv * Vector3::new(pixel.x, pixel.y, 1.0);
        let (xd, yd) = (n.x / n.z, n.y / n.z);
        if self.distortion.iter().all(|&d| d == 0.0) {
            return (xd, yd);
        }
        let [k1, k2, p1, p2, k3] = self.distortion;
        let (mut x, mut y) = (xd, yd);
        for _ in 0..UNDISTORT_ITERATIONS {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            let dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
            let dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
            let (next_x, next_y) = ((xd - dx) / radial, (yd - dy) / radial);
            let step = (next_x - x).abs().max((next_y - y).abs());
            (x, y) = (next_x, next_y);
            if step < UNDISTORT_TOLERANCE {
                break;
            }
        }
        (x, y)
    }

    /// The viewing ray of a pixel: origin at the camera centre, unit direction in world frame.
    pub fn ray(&self, pixel: &Point2<f64>) -> (Point3<f64>, Vector3<f64>) {
        let (x, y) = self.undistort(pixel);
        let dir = self.rotation.transpose() * Vector3::new(x, y, 1.0);
        (self.center(), dir.normalize())
    }

    /// Where the pixel's ray meets the horizontal plane z = `height`, if in front of the camera.
    pub fn back_project_to_plane(&self, pixel: &Point2<f64>, height: f64) -> Option<Point3<f64>> {
        let (origin, dir) = self.ray(pixel);
        if dir.z.abs() < 1e-12 {
            return None;
        }
        let s = (height - origin.z) / dir.z;
        (s > 0.0).then(|| origin + dir * s)
    }

    /// Where the pixel's ray meets the ground plane z = 0.
    pub fn back_project_to_ground(&self, pixel: &Point2<f64>) -> Option<Point3<f64>> {
        self.back_project_to_plane(pixel, 0.0)
    }

    /// The same camera for images resized to `width` × `height`: intrinsics scale, pose stays.
    pub fn scaled_to(&self, width: u32, height: u32) -> Camera {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        let scale = Matrix3::new(sx, 0.0, 0.0, 0.0, sy, 0.0, 0.0, 0.0, 1.0);
        let scaled = Camera::new(
            self.name.clone(),
            scale * self.k,
            self.distortion,
            self.rvec,
            self.tvec,
            width,
            height,
        )
        .expect("scaling a valid camera by positive factors keeps it valid");
        if self.left_handed_world {
            scaled.in_left_handed_world()
        } else {
            scaled
        }
    }
}

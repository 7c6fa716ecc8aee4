//! The camera model that turns disparities into points (focal and baseline, or OpenCV's Q, as
//! `dgor-gpu refine --ply` uses) and the orbit camera the 3D view is seen through, with glam.

use dgor_gpu::pointcloud::Reprojection;
use glam::{Mat4, Vec3};

/// OpenCV's disparity-to-depth matrix for a reprojection: `[X Y Z W]ᵀ = Q·[x y d 1]ᵀ`, the point
/// in the left camera's frame (x right, y down, z forward) is `(X, Y, Z)/W`.
pub fn q_matrix(reprojection: &Reprojection) -> [[f64; 4]; 4] {
    match *reprojection {
        Reprojection::Pinhole {
            focal_px,
            baseline,
            cx,
            cy,
        } => [
            [1.0, 0.0, 0.0, -cx],
            [0.0, 1.0, 0.0, -cy],
            [0.0, 0.0, 0.0, focal_px],
            [0.0, 0.0, 1.0 / baseline, 0.0],
        ],
        Reprojection::Q(q) => q,
    }
}

/// Q as the column-major matrix WGSL multiplies `vec4(x, y, d, 1)` by.
pub fn q_columns(reprojection: &Reprojection) -> [[f32; 4]; 4] {
    let q = q_matrix(reprojection);
    std::array::from_fn(|c| std::array::from_fn(|r| q[r][c] as f32))
}

/// From the left camera's frame (y down, z forward) to the viewer's right-handed, y-up world
/// in which the camera looks down −z.
fn camera_to_world() -> Mat4 {
    Mat4::from_scale(Vec3::new(1.0, -1.0, -1.0))
}

/// The viewer's start pose (and R's): turned 25° about the surface, 35° above it, 1.4 times as
/// far from it as the laparoscope.
pub const START_YAW_DEG: f32 = 25.0;
pub const START_PITCH_DEG: f32 = 35.0;
pub const START_DISTANCE: f32 = 1.4;

/// Where the orbit camera is: the point it turns about, its turn and its distance.
#[derive(Clone, Copy, Debug)]
struct Pose {
    pivot: Vec3,
    yaw: f32,
    pitch: f32,
    distance: f32,
}

/// A camera orbiting a pivot on the surface: drag turns it, the wheel moves it closer or
/// farther, a right drag moves the pivot. Its laparoscope pose (yaw = pitch = 0 at the pivot's
/// distance) is where the left camera is, with the same field of view, so it sees what the
/// laparoscope sees; it starts from a turned, farther pose so the relief shows.
#[derive(Clone, Debug)]
pub struct OrbitCamera {
    pose: Pose,
    start: Pose,
    laparoscope: Pose,
    fov_y: f32,
}

impl OrbitCamera {
    /// Orbits the point the centre pixel has at `disparity` (a typical one of the scene),
    /// starting at the laparoscope pose.
    pub fn new(
        reprojection: &Reprojection,
        (width, height): (usize, usize),
        disparity: f32,
    ) -> Self {
        let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
        let centre = reprojection
            .point(cx, cy, disparity as f64)
            .unwrap_or([0.0, 0.0, 100.0]);
        let camera_point = Vec3::new(centre[0] as f32, centre[1] as f32, centre[2] as f32);
        let pivot = camera_to_world().transform_point3(camera_point);
        let focal = q_matrix(reprojection)[2][3].abs().max(1e-6) as f32;
        let laparoscope = Pose {
            pivot,
            yaw: 0.0,
            pitch: 0.0,
            distance: pivot.length().max(1e-3),
        };
        Self {
            pose: laparoscope,
            start: laparoscope,
            laparoscope,
            fov_y: 2.0 * (height as f32 / 2.0 / focal).atan(),
        }
    }

    /// Starts (and resets to) a pose turned by `yaw` and `pitch` (radians) and `distance`
    /// times as far from the pivot as the laparoscope.
    pub fn starting_at(mut self, yaw: f32, pitch: f32, distance: f32) -> Self {
        self.start = Pose {
            yaw,
            pitch: pitch.clamp(-89f32.to_radians(), 89f32.to_radians()),
            distance: self.laparoscope.distance * distance.max(0.05),
            ..self.laparoscope
        };
        self.pose = self.start;
        self
    }

    /// To the laparoscope's own view.
    pub fn view_as_laparoscope(&mut self) {
        self.pose = self.laparoscope;
    }

    /// Back to where it started.
    pub fn reset(&mut self) {
        self.pose = self.start;
    }

    /// Turns by a drag of `(dx, dy)` window pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        let limit = 89f32.to_radians();
        self.pose.yaw -= dx * 0.008;
        self.pose.pitch = (self.pose.pitch + dy * 0.008).clamp(-limit, limit);
    }

    /// Moves the pivot with a drag of `(dx, dy)` pixels in a window `height` pixels tall, so
    /// the surface follows the cursor.
    pub fn pan(&mut self, dx: f32, dy: f32, height: f32) {
        let (_, right, up) = self.frame();
        let per_pixel = 2.0 * self.pose.distance * (self.fov_y / 2.0).tan() / height.max(1.0);
        self.pose.pivot += (-dx * right + dy * up) * per_pixel;
    }

    /// Moves closer (`steps` > 0) or farther, by 10 % a step.
    pub fn zoom(&mut self, steps: f32) {
        let home = self.laparoscope.distance;
        self.pose.distance =
            (self.pose.distance * 0.9f32.powf(steps)).clamp(home * 0.05, home * 20.0);
    }

    /// The eye's offset direction from the pivot, and the view's right and up axes.
    fn frame(&self) -> (Vec3, Vec3, Vec3) {
        let (sy, cy) = self.pose.yaw.sin_cos();
        let (sp, cp) = self.pose.pitch.sin_cos();
        let back = Vec3::new(sy * cp, sp, cy * cp);
        let right = Vec3::Y.cross(back).normalize();
        let up = back.cross(right);
        (back, right, up)
    }

    /// From the left camera's frame to clip space, for a viewport of `aspect` = width/height.
    pub fn camera_to_clip(&self, aspect: f32) -> Mat4 {
        let (back, _, up) = self.frame();
        let eye = self.pose.pivot + back * self.pose.distance;
        let view = Mat4::look_at_rh(eye, self.pose.pivot, up);
        let near = self.pose.distance * 0.02;
        let far = self.pose.distance + 20.0 * self.laparoscope.distance;
        let projection = Mat4::perspective_rh(self.fov_y, aspect.max(1e-3), near, far);
        projection * view * camera_to_world()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pinhole() -> Reprojection {
        Reprojection::Pinhole {
            focal_px: 155.25,
            baseline: 4.4,
            cx: 95.5,
            cy: 79.5,
        }
    }

    /// At its laparoscope pose the orbit camera is the left camera: a pixel's point projects
    /// back onto that pixel.
    #[test]
    fn the_laparoscope_pose_is_the_left_camera() {
        let r = pinhole();
        let mut camera = OrbitCamera::new(&r, (192, 160), 6.83).starting_at(0.5, 0.4, 2.0);
        camera.orbit(30.0, -10.0);
        camera.view_as_laparoscope();
        let clip = camera.camera_to_clip(192.0 / 160.0);
        for (x, y, d) in [(10.0, 20.0, 5.0), (150.0, 140.0, 9.0), (95.5, 79.5, 6.83)] {
            let p = r.point(x, y, d).unwrap();
            let c = clip * glam::Vec4::new(p[0] as f32, p[1] as f32, p[2] as f32, 1.0);
            let ndc = c.truncate() / c.w;
            let pixel = (
                (ndc.x + 1.0) / 2.0 * 192.0 - 0.5,
                (1.0 - ndc.y) / 2.0 * 160.0 - 0.5,
            );
            assert!(
                (pixel.0 - x as f32).abs() < 1e-2 && (pixel.1 - y as f32).abs() < 1e-2,
                "({x}, {y}) came back at {pixel:?}"
            );
            assert!(
                (0.0..=1.0).contains(&ndc.z),
                "depth {} outside [0, 1]",
                ndc.z
            );
        }
    }

    #[test]
    fn pinhole_q_matrix_reprojects_as_the_library_does() {
        let r = pinhole();
        let q = q_matrix(&r);
        let v = [30.0, 40.0, 7.0, 1.0];
        let h: Vec<f64> = (0..4)
            .map(|i| (0..4).map(|j| q[i][j] * v[j]).sum())
            .collect();
        let expected = r.point(30.0, 40.0, 7.0).unwrap();
        for k in 0..3 {
            assert!(
                (h[k] / h[3] - expected[k]).abs() < 1e-9,
                "{h:?} vs {expected:?}"
            );
        }
    }
}

//! The pinhole camera.

use glam::Vec3;

use super::scene::CameraDesc;

pub struct PinholeCamera {
    origin: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    /// tan(vfov/2) and tan(vfov/2)·aspect: the image plane's half extents at distance 1.
    half_h: f32,
    half_w: f32,
    width: f32,
    height: f32,
}

impl PinholeCamera {
    /// `desc` must have passed `SceneDesc::check` (distinct look_from/look_at, up not parallel).
    pub fn new(desc: &CameraDesc, width: u32, height: u32) -> Self {
        let origin = Vec3::from(desc.look_from);
        let forward = (Vec3::from(desc.look_at) - origin).normalize();
        let right = forward.cross(Vec3::from(desc.up)).normalize();
        let up = right.cross(forward);
        let half_h = (desc.vfov_deg.to_radians() * 0.5).tan();
        PinholeCamera {
            origin,
            forward,
            right,
            up,
            half_h,
            half_w: half_h * width as f32 / height as f32,
            width: width as f32,
            height: height as f32,
        }
    }

    /// The ray through film position (x, y) in pixels, y down from the top row.
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> (Vec3, Vec3) {
        let sx = (2.0 * x / self.width - 1.0) * self.half_w;
        let sy = (1.0 - 2.0 * y / self.height) * self.half_h;
        let d = (self.forward + self.right * sx + self.up * sy).normalize();
        (self.origin, d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_corners_span_the_field_of_view() {
        // A 90° vertical fov on a square image: the top-centre ray is 45° above forward, the
        // left-centre ray 45° to the left (tan 45° = 1).
        let c = PinholeCamera::new(
            &CameraDesc {
                look_from: [0.0; 3],
                look_at: [0.0, 0.0, -1.0],
                up: [0.0, 1.0, 0.0],
                vfov_deg: 90.0,
            },
            100,
            100,
        );
        let (_, top) = c.ray(50.0, 0.0);
        assert!((top - Vec3::new(0.0, 1.0, -1.0).normalize()).length() < 1e-6);
        let (_, left) = c.ray(0.0, 50.0);
        assert!((left - Vec3::new(-1.0, 0.0, -1.0).normalize()).length() < 1e-6);
    }
}

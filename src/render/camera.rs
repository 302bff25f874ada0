//! Model / view / projection, multiplied once on the CPU as in the thesis.

use glam::camera::rh::{proj::opengl::perspective, view::look_at_mat4};
use glam::{Mat4, Vec3};

use crate::scene;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub model: Mat4,
    pub view: Mat4,
    pub projection: Mat4,
}

impl Camera {
    pub fn new(c: &scene::Camera, width: u32, height: u32) -> Camera {
        let aspect = width as f32 / height as f32;
        Camera {
            model: Mat4::IDENTITY,
            view: look_at_mat4(Vec3::from(c.eye), Vec3::from(c.look_at), Vec3::from(c.up)),
            projection: perspective(c.fov_y_deg.to_radians(), aspect, c.near, c.far),
        }
    }

    pub fn mvp(&self) -> Mat4 {
        self.projection * self.view * self.model
    }

    /// Pixels per world unit at clip-space w = 1: a sphere of diameter d at view depth z spans
    /// `d · scale / z` pixels vertically. The point shader uses it to shrink sprites with
    /// distance exactly as perspective shrinks any object.
    pub fn point_scale(&self, viewport_height: u32) -> f32 {
        0.5 * viewport_height as f32 * self.projection.y_axis.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_point_projects_to_the_centre() {
        let s = scene::Camera::default();
        let cam = Camera::new(&s, 640, 480);
        let p = cam.mvp() * Vec3::from(s.look_at).extend(1.0);
        assert!((p.x / p.w).abs() < 1e-6 && (p.y / p.w).abs() < 1e-6);
        assert!((-1.0..1.0).contains(&(p.z / p.w)));
    }

    #[test]
    fn point_scale_matches_projected_size() {
        let s = scene::Camera::default();
        let cam = Camera::new(&s, 640, 480);
        // An object 1 m tall at the look-at point spans this many pixels:
        let eye = Vec3::from(s.eye);
        let target = Vec3::from(s.look_at);
        let dist = (target - eye).length();
        let up = cam.view.inverse().transform_vector3(Vec3::Y);
        let a = cam.mvp() * (target - 0.5 * up).extend(1.0);
        let b = cam.mvp() * (target + 0.5 * up).extend(1.0);
        let pixels = (b.y / b.w - a.y / a.w) * 0.5 * 480.0;
        let predicted = cam.point_scale(480) / dist;
        assert!(
            (pixels - predicted).abs() / predicted < 1e-3,
            "{pixels} vs {predicted}"
        );
    }
}

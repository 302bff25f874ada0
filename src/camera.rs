//! Model / view / projection, multiplied once on the CPU as in the thesis. GL-free: the
//! renderer draws with it and the wave simulation maps scripted mouse strokes through it.

use glam::camera::rh::{proj::opengl::perspective, view::look_at_mat4};
use glam::{Mat4, Vec3};

use crate::scene;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Eye position, world coordinates.
    pub eye: [f32; 3],
    pub model: Mat4,
    pub view: Mat4,
    pub projection: Mat4,
}

impl Camera {
    pub fn new(c: &scene::Camera, width: u32, height: u32) -> Camera {
        let aspect = width as f32 / height as f32;
        Camera {
            eye: c.eye,
            model: Mat4::IDENTITY,
            view: look_at_mat4(Vec3::from(c.eye), Vec3::from(c.look_at), Vec3::from(c.up)),
            projection: perspective(c.fov_y_deg.to_radians(), aspect, c.near, c.far),
        }
    }

    /// Where the ray through a screen point meets the horizontal plane `y = plane_y`. The screen
    /// point is normalised like a mouse position: (0, 0) top left, (1, 1) bottom right. `None`
    /// when the ray runs parallel to the plane or meets it behind the eye.
    pub fn screen_to_plane(&self, screen: [f64; 2], plane_y: f32) -> Option<Vec3> {
        let inv = self.mvp().inverse();
        let ndc_x = 2.0 * screen[0] as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * screen[1] as f32;
        let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, -1.0));
        let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        let dir = far - near;
        if dir.y.abs() < 1e-9 {
            return None;
        }
        let t = (plane_y - near.y) / dir.y;
        (t > 0.0).then(|| near + t * dir)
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
    fn screen_points_map_back_onto_the_plane() {
        let s = scene::Camera {
            eye: [0.3, 2.0, 3.0],
            look_at: [0.0, 0.0, 0.0],
            ..Default::default()
        };
        let cam = Camera::new(&s, 640, 480);
        for p in [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.7, 0.0, -0.4),
            Vec3::new(-1.0, 0.0, 0.5),
        ] {
            let c = cam.mvp() * p.extend(1.0);
            let screen = [
                (c.x / c.w * 0.5 + 0.5) as f64,
                (0.5 - c.y / c.w * 0.5) as f64,
            ];
            let hit = cam.screen_to_plane(screen, 0.0).unwrap();
            assert!((hit - p).length() < 1e-4, "{hit} vs {p}");
        }
        // Above the horizon the ray never meets the water.
        assert!(cam.screen_to_plane([0.5, -2.0], 0.0).is_none());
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

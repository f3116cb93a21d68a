//! The viewing setup that defines the built-in inputs `P` and `I` from `screen` and `depth`.
//! This is the one definition of that inverse projection: the interpreter evaluates it, the
//! runtime uses it to fill input planes, and the microcode backend lowers the same formula.

/// Screen size and perspective camera of a pass. The default is the scene format's default
/// (1280 × 1024, near 0.1, far 100, 40° vertical field of view).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub width: u32,
    pub height: u32,
    pub near: f64,
    pub far: f64,
    pub fov_y_deg: f64,
}

impl Default for View {
    fn default() -> Self {
        View {
            width: 1280,
            height: 1024,
            near: 0.1,
            far: 100.0,
            fov_y_deg: 40.0,
        }
    }
}

impl View {
    /// The eye-space distance (positive, along −z) of a depth value. `depth` is the standard
    /// perspective depth mapped to [0, 1] near to far, so `1/distance` is linear in it:
    /// `distance = near·far / (far − depth·(far − near))`.
    pub fn distance(&self, depth: f64) -> f64 {
        self.near * self.far / (self.far - depth * (self.far - self.near))
    }

    /// The depth value of a point at eye-space distance `distance` (the inverse of
    /// [`View::distance`]).
    pub fn depth_of_distance(&self, distance: f64) -> f64 {
        (self.far / (self.far - self.near)) * (1.0 - self.near / distance)
    }

    /// `P`: the eye-space position of the point seen at `screen` (pixel units, y down) with
    /// depth `depth`; the camera sits at the origin looking down −z, y up.
    pub fn eye_position(&self, screen: [f64; 2], depth: f64) -> [f64; 3] {
        let [px, py] = self.eye_slope(screen);
        let d = self.distance(depth);
        [px * d, py * d, -d]
    }

    /// The eye-space direction (x/d, y/d) through a screen point, at unit distance.
    pub fn eye_slope(&self, screen: [f64; 2]) -> [f64; 2] {
        let tan_half = (self.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = self.width as f64 / self.height as f64;
        let ndc_x = 2.0 * screen[0] / self.width as f64 - 1.0;
        let ndc_y = 1.0 - 2.0 * screen[1] / self.height as f64;
        [ndc_x * tan_half * aspect, ndc_y * tan_half]
    }

    /// `I`: the unit vector from the eye to the surface point.
    pub fn incident(&self, screen: [f64; 2], depth: f64) -> [f64; 3] {
        let p = self.eye_position(screen, depth);
        let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        [p[0] / len, p[1] / len, p[2] / len]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_round_trips_through_distance() {
        let view = View::default();
        for d in [0.1, 0.5, 1.0, 7.0, 99.0, 100.0] {
            let depth = view.depth_of_distance(d);
            assert!((view.distance(depth) - d).abs() < 1e-9 * d, "{d}");
        }
        assert_eq!(view.depth_of_distance(view.near), 0.0);
        assert!((view.depth_of_distance(view.far) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn screen_center_looks_down_minus_z() {
        let view = View::default();
        let p = view.eye_position([640.0, 512.0], 0.0);
        assert!(p[0].abs() < 1e-12 && p[1].abs() < 1e-12);
        assert!((p[2] + 0.1).abs() < 1e-12);
        // The top edge of the screen is at the half field of view, y up.
        let top = view.eye_position([640.0, 0.0], 0.0);
        let angle = (top[1] / -top[2]).atan().to_degrees();
        assert!((angle - 20.0).abs() < 1e-9, "{angle}");
    }
}

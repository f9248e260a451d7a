//! The camera controller: fly (WASD/QE and a right-button mouse look) and
//! orbit (a left-button drag or one finger, pinch to zoom) around a pivot.
//!
//! It starts from the scene's own camera and leaves `Scene::camera` alone
//! until the user first moves: an untouched window shows exactly the
//! headless frame, which is what CI compares its screenshot against.
//! Yaw and pitch (no roll) are the state, so fly and orbit can be mixed
//! without drift; pitch stays short of the poles so the view never flips.

use glam::{Mat4, Vec2, Vec3};

use super::input::Key;

/// Radians per pixel of mouse or finger movement.
pub const LOOK_SPEED: f32 = 0.005;
/// Scene units per second at the default speed.
pub const MOVE_SPEED: f32 = 2.5;
const MAX_PITCH: f32 = 1.5;

#[derive(Clone, Debug)]
pub struct CameraController {
    pub position: Vec3,
    pub yaw: f32,
    pub pitch: f32,
    /// The orbit centre.
    pub pivot: Vec3,
    held: [bool; 6],
    /// Set once the user has moved the camera.
    touched: bool,
}

fn forward(yaw: f32, pitch: f32) -> Vec3 {
    Vec3::new(pitch.cos() * yaw.sin(), pitch.sin(), -pitch.cos() * yaw.cos())
}

impl CameraController {
    /// Take over a world-to-view matrix (no roll assumed) orbiting `pivot`.
    pub fn from_view(view: Mat4, pivot: Vec3) -> Self {
        let world = view.inverse();
        let f = (-world.z_axis.truncate()).normalize_or(Vec3::NEG_Z);
        CameraController {
            position: world.w_axis.truncate(),
            yaw: f.x.atan2(-f.z),
            pitch: f.y.clamp(-1.0, 1.0).asin().clamp(-MAX_PITCH, MAX_PITCH),
            pivot,
            held: [false; 6],
            touched: false,
        }
    }

    pub fn view(&self) -> Mat4 {
        Mat4::look_to_rh(self.position, forward(self.yaw, self.pitch), Vec3::Y)
    }

    /// The view matrix once the user has moved, None before.
    pub fn moved_view(&self) -> Option<Mat4> {
        self.touched.then(|| self.view())
    }

    pub fn key(&mut self, key: Key, pressed: bool) {
        let i = match key {
            Key::W => 0,
            Key::S => 1,
            Key::A => 2,
            Key::D => 3,
            Key::Q => 4,
            Key::E => 5,
            _ => return,
        };
        self.held[i] = pressed;
    }

    /// Advance by `dt` seconds of held movement keys.
    pub fn update(&mut self, dt: f32) {
        let f = forward(self.yaw, self.pitch);
        let right = f.cross(Vec3::Y).normalize_or_zero();
        let axis = |pos: usize, neg: usize| (self.held[pos] as i32 - self.held[neg] as i32) as f32;
        let step = (f * axis(0, 1) + right * axis(3, 2) + Vec3::Y * axis(5, 4)) * MOVE_SPEED * dt;
        if step != Vec3::ZERO {
            self.position += step;
            self.touched = true;
        }
    }

    /// Turn the view in place (mouse look), by a pointer delta in pixels.
    pub fn look(&mut self, delta: Vec2) {
        self.yaw += delta.x * LOOK_SPEED;
        self.pitch = (self.pitch - delta.y * LOOK_SPEED).clamp(-MAX_PITCH, MAX_PITCH);
        self.touched = true;
    }

    /// Swing around the pivot at a constant distance, still facing it.
    pub fn orbit(&mut self, delta: Vec2) {
        let dist = (self.position - self.pivot).length().max(1e-3);
        let to_cam = (self.position - self.pivot) / dist;
        let (mut yaw, mut pitch) = ((-to_cam.x).atan2(to_cam.z), (-to_cam.y).asin());
        yaw += delta.x * LOOK_SPEED;
        pitch = (pitch - delta.y * LOOK_SPEED).clamp(-MAX_PITCH, MAX_PITCH);
        self.yaw = yaw;
        self.pitch = pitch;
        self.position = self.pivot - forward(yaw, pitch) * dist;
        self.touched = true;
    }

    /// Move toward the pivot: the distance is divided by `factor` (pinch-out > 1).
    pub fn zoom(&mut self, factor: f32) {
        if !(factor.is_finite() && factor > 0.0) {
            return;
        }
        let offset = self.position - self.pivot;
        let dist = (offset.length() / factor).clamp(0.05, 1000.0);
        self.position = self.pivot + offset.normalize_or(Vec3::Z) * dist;
        self.touched = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    #[test]
    fn taking_over_a_view_reproduces_it() {
        let view = Mat4::look_at_rh(Vec3::new(3.0, 1.5, 4.0), Vec3::new(0.0, 1.0, 0.0), Vec3::Y);
        let c = CameraController::from_view(view, Vec3::ZERO);
        assert!(c.view().abs_diff_eq(view, 1e-5), "{:?}\n{view:?}", c.view());
        assert_eq!(c.moved_view(), None, "untouched: the scene's camera stays as it is");
    }

    #[test]
    fn w_moves_forward_and_d_moves_right_at_move_speed() {
        let mut c = CameraController::from_view(Mat4::look_to_rh(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y), Vec3::ZERO);
        c.key(Key::W, true);
        c.update(1.0);
        assert!(close(c.position, Vec3::new(0.0, 0.0, -MOVE_SPEED)), "{}", c.position);
        c.key(Key::W, false);
        c.key(Key::D, true);
        c.update(0.5);
        assert!(close(c.position, Vec3::new(MOVE_SPEED / 2.0, 0.0, -MOVE_SPEED)), "{}", c.position);
        c.key(Key::D, false);
        c.key(Key::E, true);
        c.update(1.0);
        assert!((c.position.y - MOVE_SPEED).abs() < 1e-5);
        assert!(c.moved_view().is_some());
    }

    #[test]
    fn orbit_keeps_distance_and_faces_the_pivot() {
        let pivot = Vec3::new(1.0, 0.5, -2.0);
        let mut c = CameraController::from_view(Mat4::look_at_rh(pivot + Vec3::new(0.0, 0.0, 5.0), pivot, Vec3::Y), pivot);
        c.orbit(Vec2::new(314.159, 0.0)); // about 90° at LOOK_SPEED
        assert!(((c.position - pivot).length() - 5.0).abs() < 1e-4);
        let f = forward(c.yaw, c.pitch);
        assert!(close(f, (pivot - c.position).normalize()), "faces the pivot");
        assert!(close(c.position, pivot + Vec3::new(-5.0, 0.0, 0.0)), "swung a quarter turn: {}", c.position);
        // A huge vertical drag stops short of the pole.
        c.orbit(Vec2::new(0.0, -1e6));
        assert!(c.pitch.abs() <= MAX_PITCH + 1e-6);
        assert!(c.view().is_finite());
    }

    #[test]
    fn pinch_zoom_divides_the_distance_and_ignores_garbage() {
        let mut c = CameraController::from_view(Mat4::look_at_rh(Vec3::new(0.0, 0.0, 8.0), Vec3::ZERO, Vec3::Y), Vec3::ZERO);
        c.zoom(2.0);
        assert!(close(c.position, Vec3::new(0.0, 0.0, 4.0)));
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            c.zoom(bad);
        }
        assert!(close(c.position, Vec3::new(0.0, 0.0, 4.0)));
        c.zoom(1e9);
        assert!((c.position.length() - 0.05).abs() < 1e-5, "clamped near the pivot");
    }

    #[test]
    fn look_turns_without_moving() {
        let mut c = CameraController::from_view(Mat4::look_to_rh(Vec3::ONE, Vec3::NEG_Z, Vec3::Y), Vec3::ZERO);
        c.look(Vec2::new(0.0, 1e6));
        assert!(close(c.position, Vec3::ONE));
        assert!((c.pitch + MAX_PITCH).abs() < 1e-6);
    }
}

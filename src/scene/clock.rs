//! Animation time: one small type so the frame loop has a single source.
//!
//! Why frames and not wall time: a headless render of frame N must be the
//! same image on every machine and every run (goldens, the probe tests), so
//! offline time is `frame / fps` exactly ([`Clock::at_frame`]), computed in
//! f64 from the frame index rather than accumulated, so it cannot drift.
//! A window feeds wall-clock deltas instead ([`Clock::advance`]); those are
//! clamped to [`Clock::MIN_STEP`]..=[`Clock::MAX_STEP`] so a zero delta
//! (two events in one timer tick) still moves time forward and a stall (a
//! debugger, a suspended app, 10 s) advances one short step instead of
//! teleporting every animation to its end. NaN or negative deltas count as
//! zero, so they too give the minimum step.

/// Seconds per frame for offline rendering, and accumulated time for real time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    fps: f64,
    /// Accumulated real time (seconds), advanced by [`Clock::advance`].
    now: f64,
}

impl Default for Clock {
    /// 60 frames per second, time zero.
    fn default() -> Self {
        Clock { fps: 60.0, now: 0.0 }
    }
}

impl Clock {
    /// The smallest step a real-time delta becomes (1 ms).
    pub const MIN_STEP: f64 = 1e-3;
    /// The largest step a real-time delta becomes (100 ms: a 10 fps hitch).
    pub const MAX_STEP: f64 = 0.1;
    /// `--fps` range: 1 to 1000 frames per second.
    pub const FPS_RANGE: (f64, f64) = (1.0, 1000.0);

    /// A clock stepping `fps` frames per second, refused outside
    /// [`Clock::FPS_RANGE`] or when not finite.
    pub fn fixed(fps: f64) -> Result<Clock, String> {
        let (lo, hi) = Self::FPS_RANGE;
        if fps.is_finite() && (lo..=hi).contains(&fps) {
            Ok(Clock { fps, now: 0.0 })
        } else {
            Err(format!("fps must be a number from {lo} to {hi}, got {fps}"))
        }
    }

    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// The time of frame `f` (0-based) in seconds: exactly `f / fps`.
    pub fn at_frame(&self, f: u32) -> f32 {
        (f64::from(f) / self.fps) as f32
    }

    /// Advance real time by a wall-clock delta in seconds, clamped to
    /// [`Clock::MIN_STEP`]..=[`Clock::MAX_STEP`]; returns the new time.
    pub fn advance(&mut self, delta_s: f64) -> f32 {
        let d = if delta_s.is_nan() { 0.0 } else { delta_s };
        self.now += d.clamp(Self::MIN_STEP, Self::MAX_STEP);
        self.now as f32
    }

    /// The real time reached by [`Clock::advance`].
    pub fn now(&self) -> f32 {
        self.now as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_map_to_exact_times() {
        let c = Clock::fixed(30.0).expect("fps");
        assert_eq!(c.at_frame(0), 0.0);
        assert_eq!(c.at_frame(45), 1.5);
        assert_eq!(Clock::default().at_frame(120), 2.0);
        // No accumulation: frame 10⁶ at 60 fps is exact to f32.
        assert_eq!(Clock::default().at_frame(1_000_000), (1_000_000.0f64 / 60.0) as f32);
    }

    #[test]
    fn fps_outside_range_is_refused() {
        for bad in [0.0, -5.0, 0.5, 1000.5, f64::NAN, f64::INFINITY] {
            assert!(Clock::fixed(bad).is_err(), "{bad}");
        }
        assert_eq!(Clock::fixed(1.0).map(|c| c.fps()), Ok(1.0));
        assert_eq!(Clock::fixed(1000.0).map(|c| c.fps()), Ok(1000.0));
    }

    #[test]
    fn real_time_deltas_are_clamped() {
        let mut c = Clock::default();
        let close = |t: f32, want: f32| assert!((t - want).abs() < 1e-6, "{t} != {want}");
        close(c.advance(0.0), 0.001); // a zero delta still moves time forward
        close(c.advance(10.0), 0.101); // a 10 s stall is one 100 ms step
        close(c.advance(f64::NAN), 0.102);
        close(c.advance(-3.0), 0.103);
        close(c.advance(f64::INFINITY), 0.203);
        close(c.advance(0.016), 0.219); // an ordinary frame passes through
        close(c.now(), 0.219);
    }

    #[test]
    fn clamped_times_sample_an_animation() {
        // After the extreme deltas the time is finite and a track samples.
        use crate::scene::animation::{Interpolation, Track};
        use glam::Vec3;
        let track = Track { interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![Vec3::ZERO, Vec3::X] };
        let mut c = Clock::default();
        for d in [0.0, 10.0, f64::NAN, 1e300] {
            let v = track.sample(c.advance(d));
            assert!(v.is_finite() && (0.0..=1.0).contains(&v.x), "{d}: {v}");
        }
        assert!((track.sample(c.now()).x - 0.202).abs() < 1e-6, "0.001 + 0.1 + 0.001 + 0.1");
    }
}

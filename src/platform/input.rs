//! Input in the renderer's own terms: keys, the toggles they drive, touch
//! gestures, and the scripted events CI uses to drive a window.
//!
//! Why its own types instead of winit's: the mapping is what the tests pin
//! down, and it must be the same for the desktop and the tablet. The
//! platform files translate winit's events into these and nothing else, so
//! every decision below is plain CPU code with unit tests and no GPU.

use glam::Vec2;

use crate::passes::forward::ReflectionMode;

/// The keys the viewer reacts to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    W,
    A,
    S,
    D,
    /// Down and up (fly).
    Q,
    E,
    /// Cycle the reflection mode.
    R,
    /// Toggle the dynamic-object pass.
    T,
    /// Toggle the probe boxes (wireframe).
    B,
    /// Print the profiler summary.
    P,
    Escape,
}

/// What a key press asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    CycleReflections,
    ToggleDynamicPass,
    ToggleProbeBoxes,
    PrintProfile,
    Quit,
}

pub fn action_for(key: Key) -> Option<Action> {
    match key {
        Key::R => Some(Action::CycleReflections),
        Key::T => Some(Action::ToggleDynamicPass),
        Key::B => Some(Action::ToggleProbeBoxes),
        Key::P => Some(Action::PrintProfile),
        Key::Escape => Some(Action::Quit),
        Key::W | Key::A | Key::S | Key::D | Key::Q | Key::E => None,
    }
}

/// Off → infinite → local → off: the talk's three pictures in order.
pub fn next_mode(m: ReflectionMode) -> ReflectionMode {
    match m {
        ReflectionMode::Off => ReflectionMode::Infinite,
        ReflectionMode::Infinite => ReflectionMode::Local,
        ReflectionMode::Local => ReflectionMode::Off,
    }
}

/// The viewer's switchable state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Toggles {
    pub reflections: ReflectionMode,
    pub dynamic_pass: bool,
    pub probe_boxes: bool,
}

impl Toggles {
    pub fn new(reflections: ReflectionMode) -> Self {
        Toggles { reflections, dynamic_pass: true, probe_boxes: false }
    }

    /// Apply a toggle action; true when the state changed.
    pub fn apply(&mut self, a: Action) -> bool {
        match a {
            Action::CycleReflections => self.reflections = next_mode(self.reflections),
            Action::ToggleDynamicPass => self.dynamic_pass = !self.dynamic_pass,
            Action::ToggleProbeBoxes => self.probe_boxes = !self.probe_boxes,
            Action::PrintProfile | Action::Quit => return false,
        }
        true
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TouchPhase {
    Started,
    Moved,
    Ended,
    Cancelled,
}

/// What a touch sequence means to the camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gesture {
    /// One finger dragged by this many pixels.
    Orbit(Vec2),
    /// Two fingers: the distance between them grew by this factor.
    Pinch(f32),
    /// One finger down and up without moving: cycle the reflection mode.
    Tap,
}

/// A finger that moves less than this (pixels) is still a tap.
pub const TAP_SLOP: f32 = 12.0;

/// Turns touch events into gestures.
#[derive(Debug, Default)]
pub struct TouchTracker {
    /// (id, start, current) of each finger down.
    fingers: Vec<(u64, Vec2, Vec2)>,
    /// The current sequence had two fingers or moved too far for a tap.
    not_a_tap: bool,
}

impl TouchTracker {
    pub fn event(&mut self, id: u64, phase: TouchPhase, pos: Vec2) -> Option<Gesture> {
        match phase {
            TouchPhase::Started => {
                if self.fingers.is_empty() {
                    self.not_a_tap = false;
                }
                self.fingers.push((id, pos, pos));
                if self.fingers.len() > 1 {
                    self.not_a_tap = true;
                }
                None
            }
            TouchPhase::Moved => {
                let before = self.spread();
                let f = self.fingers.iter_mut().find(|f| f.0 == id)?;
                let delta = pos - f.2;
                f.2 = pos;
                if (pos - f.1).length() > TAP_SLOP {
                    self.not_a_tap = true;
                }
                match (self.fingers.len(), before, self.spread()) {
                    (1, _, _) => Some(Gesture::Orbit(delta)),
                    (_, Some(a), Some(b)) if a > 1.0 && b > 1.0 => Some(Gesture::Pinch(b / a)),
                    _ => None,
                }
            }
            TouchPhase::Ended | TouchPhase::Cancelled => {
                self.fingers.retain(|f| f.0 != id);
                let tap = phase == TouchPhase::Ended && self.fingers.is_empty() && !self.not_a_tap;
                if self.fingers.len() == 1 {
                    // Lifting one of two fingers must not count as a drag.
                    self.not_a_tap = true;
                }
                tap.then_some(Gesture::Tap)
            }
        }
    }

    /// Distance between the first two fingers.
    fn spread(&self) -> Option<f32> {
        match self.fingers.as_slice() {
            [a, b, ..] => Some((a.2 - b.2).length()),
            _ => None,
        }
    }
}

/// One scripted window event (`--script`), for CI.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScriptStep {
    /// Ask the window for this inner size.
    Resize(u32, u32),
    /// Minimise for this many milliseconds, then restore.
    Minimise(u64),
}

/// Parse `resize@150:800x450,minimise@200:500` into (frame, step) pairs,
/// sorted by frame. `minimise@N` alone pauses 500 ms; `resize@N` alone
/// halves the window.
pub fn parse_script(s: &str, initial: (u32, u32)) -> Result<Vec<(u64, ScriptStep)>, String> {
    let mut steps = Vec::new();
    for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let (what, rest) = item.split_once('@').ok_or_else(|| format!("script step {item:?}: expected WHAT@FRAME"))?;
        let (frame, arg) = match rest.split_once(':') {
            Some((f, a)) => (f, Some(a)),
            None => (rest, None),
        };
        let frame: u64 = frame.parse().map_err(|_| format!("script step {item:?}: bad frame number {frame:?}"))?;
        let step = match (what, arg) {
            ("resize", None) => ScriptStep::Resize((initial.0 / 2).max(1), (initial.1 / 2).max(1)),
            ("resize", Some(a)) => {
                let (w, h) = a.split_once('x').ok_or_else(|| format!("script step {item:?}: expected WxH"))?;
                let parse = |v: &str| v.parse::<u32>().ok().filter(|&n| (1..=16384).contains(&n));
                match (parse(w), parse(h)) {
                    (Some(w), Some(h)) => ScriptStep::Resize(w, h),
                    _ => return Err(format!("script step {item:?}: bad size")),
                }
            }
            ("minimise" | "minimize", a) => {
                let ms = a.map_or(Ok(500), |a| a.parse::<u64>()).map_err(|_| format!("script step {item:?}: bad duration"))?;
                ScriptStep::Minimise(ms)
            }
            _ => return Err(format!("script step {item:?}: unknown (resize@N[:WxH], minimise@N[:MS])")),
        };
        steps.push((frame, step));
    }
    steps.sort_by_key(|s| s.0);
    Ok(steps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_map_to_actions_and_movement_keys_to_none() {
        assert_eq!(action_for(Key::R), Some(Action::CycleReflections));
        assert_eq!(action_for(Key::T), Some(Action::ToggleDynamicPass));
        assert_eq!(action_for(Key::B), Some(Action::ToggleProbeBoxes));
        assert_eq!(action_for(Key::P), Some(Action::PrintProfile));
        assert_eq!(action_for(Key::Escape), Some(Action::Quit));
        for k in [Key::W, Key::A, Key::S, Key::D, Key::Q, Key::E] {
            assert_eq!(action_for(k), None, "{k:?}");
        }
    }

    #[test]
    fn reflection_mode_cycles_through_all_three_and_back() {
        let mut t = Toggles::new(ReflectionMode::Local);
        let mut seen = vec![];
        for _ in 0..3 {
            assert!(t.apply(Action::CycleReflections));
            seen.push(t.reflections);
        }
        assert_eq!(seen, [ReflectionMode::Off, ReflectionMode::Infinite, ReflectionMode::Local]);
        assert!(t.apply(Action::ToggleProbeBoxes) && t.probe_boxes);
        assert!(t.apply(Action::ToggleProbeBoxes) && !t.probe_boxes);
        assert!(!t.apply(Action::PrintProfile));
        assert!(t.apply(Action::ToggleDynamicPass) && !t.dynamic_pass);
    }

    #[test]
    fn a_still_finger_taps_and_a_moving_one_orbits() {
        let mut tr = TouchTracker::default();
        assert_eq!(tr.event(1, TouchPhase::Started, Vec2::new(100.0, 100.0)), None);
        assert_eq!(tr.event(1, TouchPhase::Moved, Vec2::new(103.0, 101.0)), Some(Gesture::Orbit(Vec2::new(3.0, 1.0))));
        assert_eq!(tr.event(1, TouchPhase::Ended, Vec2::new(103.0, 101.0)), Some(Gesture::Tap));
        tr.event(2, TouchPhase::Started, Vec2::new(0.0, 0.0));
        tr.event(2, TouchPhase::Moved, Vec2::new(50.0, 0.0));
        assert_eq!(tr.event(2, TouchPhase::Ended, Vec2::new(50.0, 0.0)), None, "a drag is not a tap");
        tr.event(3, TouchPhase::Started, Vec2::new(0.0, 0.0));
        assert_eq!(tr.event(3, TouchPhase::Cancelled, Vec2::new(0.0, 0.0)), None, "cancelled is not a tap");
    }

    #[test]
    fn two_fingers_pinch_by_the_ratio_of_their_spread() {
        let mut tr = TouchTracker::default();
        tr.event(1, TouchPhase::Started, Vec2::new(100.0, 100.0));
        tr.event(2, TouchPhase::Started, Vec2::new(200.0, 100.0));
        match tr.event(2, TouchPhase::Moved, Vec2::new(300.0, 100.0)) {
            Some(Gesture::Pinch(s)) => assert!((s - 2.0).abs() < 1e-6, "{s}"),
            g => panic!("expected a pinch, got {g:?}"),
        }
        // Lifting the fingers one by one after a pinch is neither a tap nor an orbit jump.
        assert_eq!(tr.event(2, TouchPhase::Ended, Vec2::new(300.0, 100.0)), None);
        assert_eq!(tr.event(1, TouchPhase::Ended, Vec2::new(100.0, 100.0)), None);
    }

    #[test]
    fn scripts_parse_with_defaults_and_reject_nonsense() {
        let s = parse_script("minimise@200, resize@150:800x450", (1280, 720)).unwrap();
        assert_eq!(s, vec![(150, ScriptStep::Resize(800, 450)), (200, ScriptStep::Minimise(500))]);
        assert_eq!(parse_script("resize@1", (1280, 720)).unwrap(), vec![(1, ScriptStep::Resize(640, 360))]);
        assert_eq!(parse_script("minimize@3:40", (8, 8)).unwrap(), vec![(3, ScriptStep::Minimise(40))]);
        assert!(parse_script("", (8, 8)).unwrap().is_empty());
        for bad in ["resize", "resize@x", "resize@1:0x5", "explode@3", "minimise@2:soon"] {
            assert!(parse_script(bad, (8, 8)).is_err(), "{bad}");
        }
    }
}

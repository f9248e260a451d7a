//! The interactive viewer: one winit application for the desktop window
//! and the Android activity (winit drives both event loops).
//!
//! What it owns is only what a platform adds: the window, its surface and
//! swapchain, the camera controller, the toggles and a ring of the last
//! frames' numbers. The frame itself is the renderer's
//! ([`ForwardRenderer::present_frame`]), the same record-and-submit as the
//! headless path.
//!
//! Lifecycle:
//! - `resumed` makes the window, the swapchain and the renderer (the probe
//!   is baked then); `suspended` (Android pauses, the surface goes away)
//!   drops all three, so nothing refers to a dead surface. A resume bakes
//!   again: simpler than keeping a renderer without targets, and a bake is
//!   a fraction of a second.
//! - A reflection-mode toggle rebuilds the renderer, because `off` has no
//!   probe and each mode compiles only its own shader variants. Dropping
//!   the old renderer waits for its frames' fences; that happens on a key
//!   press, not in the frame loop.
//! - Zero size (minimised) stops requesting redraws, so the event loop
//!   sleeps in the OS until the next event: no spinning.

use std::time::{Duration, Instant};

use glam::Vec2;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

use super::controller::CameraController;
use super::input::{self, Action, Gesture, Key, ScriptStep, Toggles, TouchPhase, TouchTracker};
use super::ring::FrameRing;
use crate::Error;
use crate::render::RenderSettings;
use crate::scene::Scene;
use crate::vk::{Context, ForwardRenderer, PresentMode, PresentStatus, Swapchain};

/// How the viewer runs.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// Render settings; width and height are the initial window size.
    pub settings: RenderSettings,
    pub present: PresentMode,
    /// Quit after this many presented frames (CI), else run until Esc.
    pub frames: Option<u64>,
    /// Scripted window events at given frame numbers (CI).
    pub script: Vec<(u64, ScriptStep)>,
    /// After the last frame, keep the window up this long (for a screenshot).
    pub hold: Duration,
    /// Animate at frame / 60 s instead of wall-clock time, so a frame matches
    /// the headless render of the same number.
    pub fixed_step: bool,
}

/// What a run did, for the caller's report.
#[derive(Clone, Debug, Default)]
pub struct ViewerReport {
    pub presented: u64,
    pub skipped: u64,
    pub swapchains: u64,
    pub suboptimal: u64,
    /// Event-loop wakeups while minimised, and how long it was.
    pub paused_wakeups: u64,
    pub paused: Duration,
    pub final_size: (u32, u32),
}

/// Why no frame is drawn now.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Pause {
    Running,
    /// Minimised since then: until a time (scripted) or a non-zero resize.
    Minimised {
        since: Instant,
        until: Option<Instant>,
    },
    /// The last frame is held on screen until then, then the viewer quits.
    Holding(Instant),
}

struct Live<'c> {
    // Drop order: renderer (waits its fences), then swapchain (explicit), then window.
    renderer: Option<ForwardRenderer<'c>>,
    swapchain: Option<Swapchain>,
    window: Window,
}

pub struct Viewer<'c> {
    ctx: &'c Context,
    scene: Scene,
    opts: ViewerOptions,
    live: Option<Live<'c>>,
    controller: CameraController,
    toggles: Toggles,
    touch: TouchTracker,
    drag: Option<(MouseButton, Vec2)>,
    cursor: Vec2,
    ring: FrameRing,
    start: Instant,
    last_frame: Option<Instant>,
    last_title: Instant,
    pause: Pause,
    report: ViewerReport,
    pub error: Option<Error>,
}

fn key_of(code: KeyCode) -> Option<Key> {
    Some(match code {
        KeyCode::KeyW => Key::W,
        KeyCode::KeyA => Key::A,
        KeyCode::KeyS => Key::S,
        KeyCode::KeyD => Key::D,
        KeyCode::KeyQ => Key::Q,
        KeyCode::KeyE => Key::E,
        KeyCode::KeyR => Key::R,
        KeyCode::KeyT => Key::T,
        KeyCode::KeyB => Key::B,
        KeyCode::KeyP => Key::P,
        KeyCode::Escape => Key::Escape,
        _ => return None,
    })
}

impl<'c> Viewer<'c> {
    pub fn new(ctx: &'c Context, scene: Scene, opts: ViewerOptions) -> Self {
        let b = scene.bounds();
        let controller = CameraController::from_view(scene.camera.view, (b.min + b.max) * 0.5);
        let toggles = Toggles::new(opts.settings.reflections);
        Viewer {
            ctx,
            scene,
            opts,
            live: None,
            controller,
            toggles,
            touch: TouchTracker::default(),
            drag: None,
            cursor: Vec2::ZERO,
            ring: FrameRing::default(),
            start: Instant::now(),
            last_frame: None,
            last_title: Instant::now(),
            pause: Pause::Running,
            report: ViewerReport::default(),
            error: None,
        }
    }

    pub fn report(&self) -> &ViewerReport {
        &self.report
    }

    fn fail(&mut self, el: &ActiveEventLoop, e: impl Into<Error>) {
        self.error = Some(e.into());
        el.exit();
    }

    fn open(&mut self, el: &ActiveEventLoop) -> Result<(), Error> {
        let (w, h) = (self.opts.settings.width, self.opts.settings.height);
        let attrs = Window::default_attributes()
            .with_title("refllab")
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h))
            .with_position(winit::dpi::PhysicalPosition::new(0, 0));
        let window = el.create_window(attrs).map_err(|e| Error::Platform(format!("cannot open a window: {e}")))?;
        let size = window.inner_size();
        let display = window.display_handle().map_err(|e| Error::Platform(e.to_string()))?.as_raw();
        let handle = window.window_handle().map_err(|e| Error::Platform(e.to_string()))?.as_raw();
        let sc = Swapchain::new(self.ctx, display, handle, (size.width, size.height), self.opts.present)?;
        self.live = Some(Live { renderer: None, swapchain: Some(sc), window });
        self.rebuild()
    }

    /// (Re)make the renderer for the current toggles.
    fn rebuild(&mut self) -> Result<(), Error> {
        let Some(live) = self.live.as_mut() else { return Ok(()) };
        let Some(sc) = live.swapchain.as_mut() else { return Ok(()) };
        if let Some(old) = live.renderer.take() {
            drop(old);
            sc.frames_done(self.ctx);
        }
        let settings = RenderSettings { reflections: self.toggles.reflections, ..self.opts.settings.clone() };
        let mut r = ForwardRenderer::presenting(self.ctx, &self.scene, &settings, sc)?;
        r.set_probe_boxes(&self.scene, self.toggles.probe_boxes)?;
        r.set_dynamic(self.toggles.dynamic_pass);
        live.renderer = Some(r);
        self.report.swapchains = self.report.swapchains.max(sc.generation());
        Ok(())
    }

    /// Drop the renderer, the swapchain and the window (surface lost, or quitting).
    pub fn close(&mut self) {
        if let Some(mut live) = self.live.take() {
            drop(live.renderer.take());
            if let Some(sc) = live.swapchain.take() {
                self.report.swapchains = self.report.swapchains.max(sc.generation());
                sc.destroy(self.ctx);
            }
        }
    }

    fn action(&mut self, el: &ActiveEventLoop, a: Action) {
        match a {
            Action::Quit => el.exit(),
            Action::PrintProfile => println!("{}", self.summary()),
            Action::CycleReflections => {
                self.toggles.apply(a);
                log::info!("reflections: {:?}", self.toggles.reflections);
                if let Err(e) = self.rebuild() {
                    self.fail(el, e);
                }
            }
            Action::ToggleDynamicPass => {
                self.toggles.apply(a);
                let on = self.toggles.dynamic_pass;
                let built = self.live.as_mut().and_then(|l| l.renderer.as_mut()).map(|r| r.set_dynamic(on));
                log::info!("dynamic pass {}{}", on_off(on), if built == Some(false) { " (this scene has none)" } else { "" });
            }
            Action::ToggleProbeBoxes => {
                self.toggles.apply(a);
                log::info!("probe boxes {}", on_off(self.toggles.probe_boxes));
                let on = self.toggles.probe_boxes;
                let r = self.live.as_mut().and_then(|l| l.renderer.as_mut()).map(|r| r.set_probe_boxes(&self.scene, on));
                if let Some(Err(e)) = r {
                    self.fail(el, e);
                }
            }
        }
    }

    /// The profiler's summary of the last [`super::ring::SUMMARY_FRAMES`] frames.
    pub fn summary(&self) -> String {
        self.ring.summary()
    }

    fn gesture(&mut self, el: &ActiveEventLoop, g: Gesture) {
        match g {
            Gesture::Orbit(d) => self.controller.orbit(d),
            Gesture::Pinch(s) => self.controller.zoom(s),
            Gesture::Tap => self.action(el, Action::CycleReflections),
        }
    }

    fn frame(&mut self, el: &ActiveEventLoop) {
        if self.pause != Pause::Running {
            return;
        }
        let now = Instant::now();
        let dt = self.last_frame.map_or(0.0, |l| (now - l).as_secs_f32()).min(0.1);
        self.controller.update(dt);
        if let Some(v) = self.controller.moved_view() {
            self.scene.camera.view = v;
        }
        let t = if self.opts.fixed_step { self.report.presented as f32 / 60.0 } else { (now - self.start).as_secs_f32() };
        let Some(live) = self.live.as_mut() else { return };
        let (Some(r), Some(sc)) = (live.renderer.as_mut(), live.swapchain.as_mut()) else { return };
        let out = match r.present_frame(&self.scene, t, sc) {
            Ok(o) => o,
            Err(e) => return self.fail(el, e),
        };
        self.report.swapchains = self.report.swapchains.max(sc.generation());
        self.report.final_size = sc.extent();
        if let Some((n, gpu)) = out.completed {
            self.ring.set_gpu(n, gpu);
        }
        match out.status {
            PresentStatus::Skipped => self.report.skipped += 1,
            PresentStatus::Presented { suboptimal } => {
                self.report.suboptimal += u64::from(suboptimal);
                self.report.presented += 1;
            }
        }
        if let Some((n, mut st)) = out.frame {
            st.frame_ms = self.last_frame.map_or(0.0, |l| (now - l).as_secs_f64() * 1e3);
            self.last_frame = Some(now);
            self.ring.push(n, st);
        }
        self.after_frame(now);
    }

    fn after_frame(&mut self, now: Instant) {
        let n = self.report.presented;
        let Some(live) = self.live.as_ref() else { return };
        if now - self.last_title > Duration::from_millis(250) {
            let ms = self.ring.recent_median_ms(30);
            live.window.set_title(&format!("refllab: {ms:.2} ms/frame, reflections {:?}", self.toggles.reflections));
            self.last_title = now;
        }
        let steps: Vec<ScriptStep> = self.opts.script.iter().filter(|(f, _)| *f == n).map(|s| s.1).collect();
        self.opts.script.retain(|(f, _)| *f != n);
        for step in steps {
            match step {
                ScriptStep::Resize(w, h) => {
                    log::info!("script: frame {n}: resize to {w}×{h}");
                    let _ = live.window.request_inner_size(winit::dpi::PhysicalSize::new(w, h));
                }
                ScriptStep::Minimise(ms) => {
                    log::info!("script: frame {n}: minimise for {ms} ms");
                    live.window.set_minimized(true);
                    self.pause = Pause::Minimised { since: now, until: Some(now + Duration::from_millis(ms)) };
                }
            }
        }
        if self.opts.frames.is_some_and(|f| n >= f) {
            if !self.opts.hold.is_zero() {
                println!("window: holding frame {n} for {} ms", self.opts.hold.as_millis());
            }
            self.pause = Pause::Holding(now + self.opts.hold);
        }
    }
}

fn on_off(b: bool) -> &'static str {
    if b { "on" } else { "off" }
}

impl ApplicationHandler for Viewer<'_> {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.live.is_none() {
            if let Err(e) = self.open(el) {
                return self.fail(el, e);
            }
        }
        if let Some(l) = &self.live {
            l.window.request_redraw();
        }
    }

    fn suspended(&mut self, _el: &ActiveEventLoop) {
        log::info!("suspended: releasing the surface");
        self.close();
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                if let Some(sc) = self.live.as_mut().and_then(|l| l.swapchain.as_mut()) {
                    sc.resized(size.width, size.height);
                }
                let zero = size.width == 0 || size.height == 0;
                match self.pause {
                    Pause::Running if zero => self.pause = Pause::Minimised { since: Instant::now(), until: None },
                    Pause::Minimised { since, until: None } if !zero => self.restore(since),
                    _ => {}
                }
            }
            WindowEvent::RedrawRequested => self.frame(el),
            WindowEvent::KeyboardInput { event, .. } => {
                let PhysicalKey::Code(code) = event.physical_key else { return };
                let Some(key) = key_of(code) else { return };
                let pressed = event.state == ElementState::Pressed;
                self.controller.key(key, pressed);
                if let (true, false, Some(a)) = (pressed, event.repeat, input::action_for(key)) {
                    self.action(el, a);
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                self.drag = (state == ElementState::Pressed).then_some((button, self.cursor));
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = Vec2::new(position.x as f32, position.y as f32);
                let d = p - self.cursor;
                self.cursor = p;
                match self.drag {
                    Some((MouseButton::Left, _)) => self.controller.orbit(d),
                    Some((MouseButton::Right, _)) => self.controller.look(d),
                    _ => {}
                }
            }
            WindowEvent::Touch(t) => {
                let phase = match t.phase {
                    winit::event::TouchPhase::Started => TouchPhase::Started,
                    winit::event::TouchPhase::Moved => TouchPhase::Moved,
                    winit::event::TouchPhase::Ended => TouchPhase::Ended,
                    winit::event::TouchPhase::Cancelled => TouchPhase::Cancelled,
                };
                let pos = Vec2::new(t.location.x as f32, t.location.y as f32);
                if let Some(g) = self.touch.event(t.id, phase, pos) {
                    self.gesture(el, g);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, el: &ActiveEventLoop) {
        let now = Instant::now();
        match self.pause {
            Pause::Holding(until) if now >= until => return el.exit(),
            Pause::Minimised { since, until: Some(until) } if now >= until => self.restore(since),
            Pause::Holding(until) | Pause::Minimised { until: Some(until), .. } => {
                self.report.paused_wakeups += 1;
                return el.set_control_flow(ControlFlow::WaitUntil(until));
            }
            Pause::Minimised { until: None, .. } => {
                // Sleep until the window is resized back.
                self.report.paused_wakeups += 1;
                return el.set_control_flow(ControlFlow::Wait);
            }
            Pause::Running => {}
        }
        el.set_control_flow(ControlFlow::Wait);
        if let Some(l) = &self.live {
            l.window.request_redraw();
        }
    }
}

impl Viewer<'_> {
    fn restore(&mut self, since: Instant) {
        let paused = since.elapsed();
        self.report.paused += paused;
        log::info!("restored after {} ms, {} wakeup(s) while paused", paused.as_millis(), self.report.paused_wakeups);
        self.pause = Pause::Running;
        if let Some(l) = &self.live {
            l.window.set_minimized(false);
        }
    }
}

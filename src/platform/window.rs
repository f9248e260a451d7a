//! `refllab window`: the desktop entry point. It makes the event loop, the
//! Context (with the display's surface extensions) and the viewer, runs
//! until Esc or `--frames`, then tears everything down in order and reads
//! the validation log after the device is destroyed, which is when the
//! layer reports objects still alive (leaks).

use winit::event_loop::EventLoop;
use winit::raw_window_handle::HasDisplayHandle;

use super::viewer::{Viewer, ViewerOptions, ViewerReport};
use crate::Error;
use crate::vk::{Context, ContextOptions, DebugMessage, Severity};

/// What the run left behind, for the caller's verdict.
pub struct WindowRun {
    pub report: ViewerReport,
    /// The device's name, for the report line.
    pub device: String,
    /// Validation errors, and warnings not on the allow-list, including
    /// those reported while the device was destroyed.
    pub errors: Vec<DebugMessage>,
    pub disallowed_warnings: Vec<DebugMessage>,
}

pub fn run(scene: crate::scene::Scene, opts: ViewerOptions, ctx_opts: ContextOptions) -> Result<WindowRun, Error> {
    let event_loop = EventLoop::new().map_err(|e| Error::Platform(format!("no window system (is DISPLAY set?): {e}")))?;
    let display = event_loop.display_handle().map_err(|e| Error::Platform(e.to_string()))?.as_raw();
    let ctx = Context::new(&ContextOptions { surface: Some(display), ..ctx_opts })?;
    let device = ctx.info.name.clone();
    let log = ctx.debug_log_handle();
    let (report, error) = {
        let mut viewer = Viewer::new(&ctx, scene, opts);
        let ran = event_loop.run_app(&mut viewer);
        viewer.close();
        let error = viewer.error.take().or(ran.err().map(|e| Error::Platform(e.to_string())));
        (viewer.report().clone(), error)
    };
    drop(ctx);
    if let Some(e) = error {
        return Err(e);
    }
    let messages = log.messages();
    let errors = messages.iter().filter(|m| m.severity == Severity::Error).cloned().collect();
    Ok(WindowRun { report, device, errors, disallowed_warnings: log.disallowed_warnings() })
}

//! The Android entry point (NativeActivity through winit's
//! `android-native-activity`; no Java code in the APK).
//!
//! It only adapts: logging to logcat (tag `refllab`), the scene from the
//! APK's assets, the intent extra, and the app's directories. The
//! interactive part is the same [`Viewer`] as the desktop window, driven by
//! the same winit event loop; a profile runs the same `bench::profile` as
//! `refllab profile`, headless, on a thread of its own while this thread
//! keeps answering the activity's lifecycle (the activity's Java thread
//! blocks on some callbacks until the native side answers, and an app that
//! stops polling for five seconds is killed as not responding).
//!
//! Nothing here has been run on a device: this builds and links, and the
//! APK installs by `aapt` and `apksigner`'s account, which is all this
//! machine can check (see the README).

use std::ffi::{CStr, c_char, c_int};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::time::Duration;

use winit::event_loop::EventLoop;
use winit::platform::android::EventLoopBuilderExtAndroid;
use winit::platform::android::activity::AndroidApp;
use winit::raw_window_handle::HasDisplayHandle;

use super::intent::{self, IntentCommand, ProfileRequest};
use super::viewer::{Viewer, ViewerOptions};
use crate::Error;
use crate::render::RenderSettings;
use crate::vk::{Context, ContextOptions, PresentMode};

/// The asset a glTF scene is shipped as (`android/build-apk.sh --scene FILE.glb`).
const SCENE_ASSET: &CStr = c"scene.glb";

unsafe extern "C" {
    /// bionic's system-property getter (libc.so, every API level).
    fn __system_property_get(name: *const c_char, value: *mut c_char) -> c_int;
}

fn property(name: &CStr) -> Option<String> {
    // PROP_VALUE_MAX is 92 bytes, terminator included.
    let mut buf = [0 as c_char; 92];
    // SAFETY: `name` is NUL-terminated and `buf` is PROP_VALUE_MAX long, as the function requires.
    let n = unsafe { __system_property_get(name.as_ptr(), buf.as_mut_ptr()) };
    if n <= 0 {
        return None;
    }
    // SAFETY: bionic NUL-terminates the value within the buffer.
    let s = unsafe { CStr::from_ptr(buf.as_ptr()) };
    Some(s.to_string_lossy().into_owned())
}

/// "Android 14 (API 34, build UP1A...)", for the profile's metadata.
pub fn os_version() -> Option<String> {
    let release = property(c"ro.build.version.release")?;
    let sdk = property(c"ro.build.version.sdk").unwrap_or_default();
    let build = property(c"ro.build.display.id").unwrap_or_default();
    Some(format!("Android {release} (API {sdk}, build {build})"))
}

/// The `refllab` string extra of the launching intent, through JNI.
fn intent_extra(app: &AndroidApp) -> Result<Option<String>, jni::errors::Error> {
    use jni::objects::{JObject, JString};
    // SAFETY: the pointer is the process's JavaVM, valid for the app's life.
    let vm = unsafe { jni::JavaVM::from_raw(app.vm_as_ptr().cast()) }?;
    let mut env = vm.attach_current_thread()?;
    // SAFETY: the pointer is the activity's global reference, valid while the activity lives.
    let activity = unsafe { JObject::from_raw(app.activity_as_ptr().cast()) };
    let intent = env.call_method(&activity, "getIntent", "()Landroid/content/Intent;", &[])?.l()?;
    if intent.is_null() {
        return Ok(None);
    }
    let key = env.new_string("refllab")?;
    let extra = env.call_method(&intent, "getStringExtra", "(Ljava/lang/String;)Ljava/lang/String;", &[(&key).into()])?.l()?;
    if extra.is_null() {
        return Ok(None);
    }
    let text: String = env.get_string(&JString::from(extra))?.into();
    Ok(Some(text))
}

/// The scene: `scene.glb` from the assets when shipped (copied out, since the
/// loader reads files), else the built-in room.
fn load_scene(app: &AndroidApp) -> Result<crate::scene::Scene, Error> {
    let Some(mut asset) = app.asset_manager().open(SCENE_ASSET) else {
        log::info!("no {SCENE_ASSET:?} in the assets: the built-in room");
        return Ok(crate::load_scene(None)?);
    };
    let mut bytes = Vec::new();
    let dir = app.internal_data_path().ok_or_else(|| Error::Platform("no internal data path".into()))?;
    let path = dir.join("scene.glb");
    let io = |source| Error::Io { path: path.display().to_string(), source };
    asset.read_to_end(&mut bytes).map_err(io)?;
    std::fs::write(&path, &bytes).map_err(io)?;
    log::info!("scene from the assets: {} bytes", bytes.len());
    Ok(crate::load_scene(Some(&path))?)
}

fn profile(scene: &crate::scene::Scene, req: &ProfileRequest, out_dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let ctx = Context::new(&ContextOptions::default())?;
    let settings =
        RenderSettings { width: req.size.0, height: req.size.1, msaa: req.msaa, reflections: req.reflections, ..RenderSettings::default() };
    let p = crate::bench::profile(&ctx, scene, &settings, req.warmup, req.frames)?;
    for line in crate::profile::report::print_table(&p.run).lines() {
        log::info!("{line}");
    }
    let at = |n: &Option<String>| n.as_ref().map(|n| out_dir.join(n));
    let outputs = crate::bench::ProfileOutputs { json: at(&req.json), csv: at(&req.csv), plot: at(&req.plot), plot_size: (1200, 500) };
    outputs.write(&p.run)?;
    Ok(outputs.paths())
}

/// Run a profile on its own thread while this one keeps the activity answered.
fn profile_while_polling(app: &AndroidApp, scene: crate::scene::Scene, req: ProfileRequest) -> Result<(), Error> {
    let dir = app.external_data_path().ok_or_else(|| Error::Platform("no external files directory".into()))?;
    std::fs::create_dir_all(&dir).map_err(|source| Error::Io { path: dir.display().to_string(), source })?;
    let worker = std::thread::spawn(move || profile(&scene, &req, &dir));
    while !worker.is_finished() {
        app.poll_events(Some(Duration::from_millis(100)), |_| {});
    }
    let written = worker.join().map_err(|_| Error::Platform("the profile thread panicked".into()))??;
    for p in written {
        log::info!("profile: wrote {}", p.display());
    }
    Ok(())
}

fn run(app: AndroidApp) -> Result<(), Error> {
    log::info!("refllab {} on {}", env!("CARGO_PKG_VERSION"), os_version().unwrap_or_else(|| "Android (version unknown)".into()));
    let extra = intent_extra(&app).map_err(|e| Error::Platform(format!("reading the intent: {e}")))?;
    let command = intent::parse(extra.as_deref()).map_err(Error::Usage)?;
    let scene = load_scene(&app)?;
    if let IntentCommand::Profile(req) = command {
        return profile_while_polling(&app, scene, req);
    }
    let event_loop = EventLoop::builder().with_android_app(app).build().map_err(|e| Error::Platform(e.to_string()))?;
    let display = event_loop.display_handle().map_err(|e| Error::Platform(e.to_string()))?.as_raw();
    let ctx = Context::new(&ContextOptions { surface: Some(display), ..ContextOptions::default() })?;
    let opts = ViewerOptions {
        settings: RenderSettings::default(),
        present: PresentMode::Fifo,
        frames: None,
        script: Vec::new(),
        hold: Duration::ZERO,
        fixed_step: false,
    };
    let mut viewer = Viewer::new(&ctx, scene, opts);
    let ran = event_loop.run_app(&mut viewer);
    viewer.close();
    if let Some(e) = viewer.error.take() {
        return Err(e);
    }
    ran.map_err(|e| Error::Platform(e.to_string()))
}

/// Called by android-activity's `ANativeActivity_onCreate` on its own thread.
#[unsafe(no_mangle)]
fn android_main(app: AndroidApp) {
    android_logger::init_once(android_logger::Config::default().with_tag("refllab").with_max_level(log::LevelFilter::Info));
    match run(app) {
        Ok(()) => log::info!("done"),
        Err(e) => log::error!("error: {e}"),
    }
}

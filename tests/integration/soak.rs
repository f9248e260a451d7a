//! Soak: 10,000 frames of the built-in room, headless, through the library,
//! on one renderer (1,000 frames per `render()` call, so every call also
//! creates and frees its readback buffer). Two phases in one process:
//!
//! 1. **Memory**, validation off: resident memory (VmRSS) after frame 10,000
//!    must be within 1% of that after frame 1,000. On lavapipe, device memory
//!    is process memory, so this covers GPU allocations as well as the CPU
//!    side. Validation is off here because the layer's own heap use wobbles
//!    by about ±1.2% from one chunk to the next (measured: 138.4 to 140.0 MB
//!    and back, while the renderer alone stays flat to the KiB).
//! 2. **Leaks**, validation on (best practices and synchronisation
//!    validation): 2,000 more frames on a fresh context; the layer must report
//!    no error during the run, and none when the renderer and the context are
//!    destroyed (a Vulkan object still alive at vkDestroyDevice is reported as
//!    an error then).
//!
//! Ignored by default (about two minutes on lavapipe): run with
//! `cargo test --test integration -- --ignored soak:: --nocapture`.
//! `REFLLAB_SOAK_FRAMES` (default 10000, a multiple of 1000) sets phase 1's
//! length.

use std::sync::Mutex;
use std::time::Instant;

use refllab::render::RenderSettings;
use refllab::vk::{Context, ContextOptions, ForwardRenderer};

const CHUNK: u32 = 1000;

/// Vulkan messages at error level, as the debug callback logs them; caught
/// here because the leak reports come while the context is being dropped,
/// after its own log is gone.
static ERRORS: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// The tests share [`ERRORS`] and the logger: one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

fn capture_errors() -> std::sync::MutexGuard<'static, ()> {
    let guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let _ = log::set_boxed_logger(Box::new(Capture)); // once per process
    log::set_max_level(log::LevelFilter::Warn);
    ERRORS.lock().unwrap_or_else(|e| e.into_inner()).clear();
    guard
}

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, m: &log::Metadata) -> bool {
        m.level() <= log::Level::Warn
    }
    fn log(&self, r: &log::Record) {
        if r.level() <= log::Level::Warn {
            let line = format!("{}: {}", r.level(), r.args());
            eprintln!("{line}");
            if r.level() == log::Level::Error {
                ERRORS.lock().unwrap_or_else(|e| e.into_inner()).push(line);
            }
        }
    }
    fn flush(&self) {}
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
unsafe extern "C" {
    /// glibc: give free heap memory (including other threads' arenas) back
    /// to the system.
    fn malloc_trim(pad: usize) -> i32;
}

/// VmRSS of this process in KiB, after handing freed heap memory back, so
/// that what is measured is memory in use, not what malloc keeps cached for
/// lavapipe's rasterizer threads (that cache wobbles by ±1.5% from one
/// chunk to the next without trimming).
fn rss_kib() -> u64 {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only releases free memory; it is thread-safe and
    // takes no pointers.
    unsafe {
        malloc_trim(0);
    }
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS in /proc/self/status")
}

/// Render `chunks` × [`CHUNK`] frames on one renderer; VmRSS after each chunk.
fn run(ctx: &Context, scene: &refllab::scene::Scene, chunks: u32) -> Vec<u64> {
    let settings = RenderSettings { width: 320, height: 180, frames: CHUNK, ..RenderSettings::default() };
    let mut rss = Vec::new();
    let mut renderer = ForwardRenderer::new(ctx, scene, &settings).expect("renderer");
    let mut allocated = Vec::new();
    for chunk in 1..=chunks {
        let t = Instant::now();
        let out = renderer.render(scene).expect("render");
        assert_eq!(out.frames.len(), CHUNK as usize);
        assert_eq!(out.ldr_rgba8.len(), 320 * 180 * 4);
        let kib = rss_kib();
        allocated.push(renderer.memory_report());
        let ms = t.elapsed().as_secs_f64() * 1e3 / f64::from(CHUNK);
        println!("soak: frame {:>6}: VmRSS {kib} KiB, {ms:.2} ms/frame", chunk * CHUNK);
        rss.push(kib);
    }
    assert_eq!(renderer.pending_deletions(), 0, "deletion queue not drained");
    // The allocator holds exactly the same device memory after every chunk.
    println!(
        "soak: allocator (allocated, reserved) bytes after each chunk: first {:?}, last {:?}",
        allocated[0],
        allocated[allocated.len() - 1]
    );
    assert!(allocated.windows(2).all(|w| w[0] == w[1]), "the allocator grew: {allocated:?}");
    rss
}

#[test]
#[ignore = "soak: 12,000 frames, run explicitly"]
fn ten_thousand_frames_of_the_room_hold_memory_steady_and_leak_nothing() {
    let _serial = capture_errors();
    let frames: u32 = std::env::var("REFLLAB_SOAK_FRAMES").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000);
    assert!(frames >= 2 * CHUNK && frames % CHUNK == 0, "REFLLAB_SOAK_FRAMES must be a multiple of {CHUNK}, at least {}", 2 * CHUNK);
    let scene = refllab::load_scene(None).expect("built-in room");
    let install = "a Vulkan device (lavapipe: apt-get install mesa-vulkan-drivers vulkan-validationlayers)";

    // Phase 1: memory.
    let start = Instant::now();
    let ctx = Context::new(&ContextOptions::default()).expect(install);
    println!("soak: {frames} frames at 320x180 on {}, validation off", ctx.info.name);
    let rss = run(&ctx, &scene, frames / CHUNK);
    drop(ctx);
    let memory_secs = start.elapsed().as_secs_f64();
    let (first, last) = (rss[0], rss[rss.len() - 1]);
    let growth = (last as f64 - first as f64) / first as f64 * 100.0;
    println!(
        "soak: VmRSS {first} KiB at frame {CHUNK}, {last} KiB at frame {frames} ({growth:+.3}%), min {} max {} KiB; {memory_secs:.1} s",
        rss.iter().min().copied().unwrap_or(0),
        rss.iter().max().copied().unwrap_or(0)
    );

    // Phase 2: leaks, under validation.
    let start = Instant::now();
    let ctx = Context::new(&ContextOptions { validation: true, ..ContextOptions::default() }).expect(install);
    println!("soak: {} frames with validation", 2 * CHUNK);
    run(&ctx, &scene, 2);
    let during = ctx.debug_log().error_count();
    drop(ctx);
    println!("soak: validated phase {:.1} s", start.elapsed().as_secs_f64());
    let errors = ERRORS.lock().unwrap_or_else(|e| e.into_inner()).clone();

    assert!(growth.abs() <= 1.0, "VmRSS moved {growth:+.3}% between frame {CHUNK} and frame {frames}: {rss:?}");
    assert_eq!(during, 0, "validation errors during the run: {errors:#?}");
    assert!(errors.is_empty(), "validation errors (leaked objects?) at exit: {errors:#?}");
}

/// Positive control for phase 2: a renderer that is never destroyed leaves
/// its Vulkan objects alive at vkDestroyDevice, and the layer must say so,
/// or "no error at exit" above would prove nothing. (Destroying a device
/// with live children is what the check is for; lavapipe tolerates it.)
#[test]
fn a_leaked_renderer_is_reported_at_exit() {
    let _serial = capture_errors();
    let scene = refllab::load_scene(None).expect("built-in room");
    let ctx = Context::new(&ContextOptions { validation: true, ..ContextOptions::default() })
        .expect("a Vulkan device (lavapipe: apt-get install mesa-vulkan-drivers vulkan-validationlayers)");
    let settings = RenderSettings { width: 32, height: 32, ..RenderSettings::default() };
    let mut renderer = ForwardRenderer::new(&ctx, &scene, &settings).expect("renderer");
    renderer.render(&scene).expect("render");
    std::mem::forget(renderer);
    drop(ctx);
    let errors = ERRORS.lock().unwrap_or_else(|e| e.into_inner()).clone();
    assert!(errors.iter().any(|e| e.contains("vkDestroyDevice")), "no leak reported at vkDestroyDevice: {errors:#?}");
}

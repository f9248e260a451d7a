//! The desktop window under Xvfb on lavapipe: 300 frames with a resize
//! halfway and a minimise, exit 0 with validation clean (leaks included,
//! since the log is read after the device is destroyed), and a screenshot
//! of the held last frame compared by FLIP with the headless render of the
//! same frame number and camera. The negative control is the same
//! screenshot against a headless render without reflections.
//!
//! Skips (with a message) when neither DISPLAY nor an `Xvfb` binary is
//! available, unless REFLLAB_REQUIRE_WINDOW=1 (CI sets it), when a skip is
//! a failure. Needs ImageMagick's `import` for the screenshot.

use crate::common;
use common::*;

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Xvfb(Child);

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn on_path(bin: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join(bin).is_file()))
}

/// A display to use: our own Xvfb when the binary exists, else $DISPLAY.
/// The number is one no other X server holds (no lock file, no socket), and
/// the server must still be ours once its socket appears: on a shared
/// machine a taken number would otherwise put the window on someone else's
/// display.
fn display() -> Option<(String, Option<Xvfb>)> {
    if on_path("Xvfb") {
        let free = |n: &u32| {
            let taken = |p: String| std::path::Path::new(&p).exists();
            !taken(format!("/tmp/.X{n}-lock")) && !taken(format!("/tmp/.X11-unix/X{n}"))
        };
        let n = (0..500).map(|i| 90 + (std::process::id() + i) % 500).find(free)?;
        let name = format!(":{n}");
        let child =
            Command::new("Xvfb").args([&name, "-screen", "0", "1280x720x24", "-nolisten", "tcp"]).stderr(Stdio::null()).spawn().ok()?;
        let mut guard = Xvfb(child);
        // Ready when its socket exists.
        let sock = format!("/tmp/.X11-unix/X{n}");
        let t = Instant::now();
        while !std::path::Path::new(&sock).exists() {
            if t.elapsed() > Duration::from_secs(10) {
                return None;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        if !matches!(guard.0.try_wait(), Ok(None)) {
            return None;
        }
        return Some((name, Some(guard)));
    }
    std::env::var("DISPLAY").ok().filter(|d| !d.is_empty()).map(|d| (d, None))
}

fn skip(why: &str) {
    if std::env::var_os("REFLLAB_REQUIRE_WINDOW").is_some_and(|v| v == "1") {
        panic!("REFLLAB_REQUIRE_WINDOW=1 but {why}");
    }
    eprintln!("SKIPPED: {why} (install xvfb and imagemagick, or set DISPLAY)");
}

const FRAMES: &str = "300";
const INITIAL: &str = "640x360";
const FINAL: (u32, u32) = (480, 270);

#[test]
fn window_survives_resize_and_minimise_and_matches_the_headless_frame() {
    let Some((disp, _xvfb)) = display() else { return skip("no DISPLAY and no Xvfb") };
    if !on_path("import") {
        return skip("no ImageMagick `import` for the screenshot");
    }
    let out = out_dir();
    let shot = out.join("window-shot.png");
    let _ = std::fs::remove_file(&shot);
    let script = format!("resize@150:{}x{},minimise@200:400", FINAL.0, FINAL.1);
    let mut child = refllab()
        .env("DISPLAY", &disp)
        .env("RUST_LOG", "info")
        .args(["window", "--size", INITIAL, "--frames", FRAMES, "--script", &script, "--hold-ms", "4000", "--validate"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn refllab window");
    let stdout = child.stdout.take().expect("stdout");
    let mut lines = BufReader::new(stdout).lines();
    let mut seen = Vec::new();
    // Wait for the held frame, then take the screenshot of the window's corner.
    for line in lines.by_ref() {
        let line = line.expect("read stdout");
        seen.push(line.clone());
        if line.starts_with("window: holding frame") {
            let geometry = format!("{}x{}+0+0", FINAL.0, FINAL.1);
            let o =
                Command::new("import").env("DISPLAY", &disp).args(["-window", "root", "-crop", &geometry, "+repage"]).arg(&shot).output();
            let o = o.expect("run import");
            assert!(o.status.success(), "import: {}", String::from_utf8_lossy(&o.stderr));
            break;
        }
    }
    seen.extend(lines.map_while(Result::ok));
    let o = child.wait_with_output().expect("wait for refllab window");
    let log = format!("stdout:\n{}\nstderr:\n{}", seen.join("\n"), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "{log}");
    let all = seen.join("\n");
    assert!(all.contains("validation: 0 error(s), 0 disallowed warning(s)"), "{log}");
    assert!(all.contains(&format!("window: {FRAMES} frame(s) presented")), "{log}");
    assert!(all.contains(&format!("final size {}x{}", FINAL.0, FINAL.1)), "{log}");
    let report = seen.iter().find(|l| l.starts_with("window: ") && l.contains("presented")).expect("report line");
    let num = |after: &str| -> u64 {
        let i = report.find(after).unwrap_or_else(|| panic!("{after} in {report}"));
        report[..i].split_whitespace().last().and_then(|w| w.parse().ok()).unwrap_or_else(|| panic!("{report}"))
    };
    assert!(num(" swapchain(s)") >= 2, "the resize recreated the swapchain: {report}");
    let paused_ms = num(" ms with");
    assert!(paused_ms >= 400, "minimised for 400 ms: {report}");
    assert!(num(" wakeup(s)") < 20, "no spinning while paused: {report}");
    eprintln!("{report}");

    // The same frame and camera, headless, at the final size, through the
    // same frame shape: a window keeps the tone-map subpass, where headless
    // would take the one-subpass frame (tone map in the mesh shader, no HDR
    // attachment), whose rounding differs (mean FLIP about 0.019 here).
    let size = format!("{}x{}", FINAL.0, FINAL.1);
    let render = |name: &str, extra: &[&str]| {
        let p = out.join(name);
        let args = ["render", "--size", &size, "--frames", FRAMES, "--tonemap-subpass", "--out"];
        let o = run(refllab().args(args).arg(&p).args(extra));
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        p
    };
    let headless = render("window-headless.png", &[]);
    let other = render("window-headless-off.png", &["--reflections", "off"]);
    let same = flip_between(&shot, &headless);
    let control = flip_between(&shot, &other);
    eprintln!("window vs headless: mean FLIP {same:.5}; against reflections off (negative control): {control:.5}");
    assert!(same < 0.01, "the window shows the headless frame: mean FLIP {same}");
    assert!(control > 5.0 * same.max(0.002), "the control must differ clearly: {control} vs {same}");
}

/// The window's leak check reads the log after the device is gone: prove
/// that a leaked object shows up there as an error (and that a clean run has none).
#[test]
fn a_leaked_object_is_a_validation_error_at_device_destruction() {
    use refllab::vk::{Context, ContextOptions, Severity};
    for leak in [false, true] {
        let ctx = Context::new(&ContextOptions { validation: true, ..ContextOptions::default() }).expect("lavapipe with validation");
        let log = ctx.debug_log_handle();
        if leak {
            ctx.leak_a_semaphore().expect("semaphore");
        }
        let before = log.error_count();
        drop(ctx);
        let leaks: Vec<_> = log.messages().into_iter().filter(|m| m.severity == Severity::Error).collect();
        assert_eq!(before, 0, "no error before teardown");
        if leak {
            assert!(leaks.iter().any(|m| m.text.contains("VkSemaphore")), "the leaked semaphore is reported: {leaks:?}");
        } else {
            assert!(leaks.is_empty(), "a clean teardown reports nothing: {leaks:?}");
        }
    }
}

/// The probe-box overlay draws lines over the frame when on, and when off it
/// is gone (no pipeline) and the frame is the plain one again: in each
/// frame shape it can be drawn in (the one-subpass frame, with and without
/// MSAA, and the tone-map subpass a window keeps). Its pipeline is made for
/// the pass's last subpass; one made for a subpass the pass lacks crashed
/// lavapipe (VUID-VkGraphicsPipelineCreateInfo-renderPass-06046).
#[test]
fn probe_boxes_overlay_draws_when_on_and_is_pruned_when_off() {
    use refllab::render::RenderSettings;
    use refllab::vk::{Context, ContextOptions, ForwardRenderer};
    let ctx = Context::new(&ContextOptions { validation: true, ..ContextOptions::default() }).expect("lavapipe");
    let scene = refllab::load_scene(None).expect("room");
    // The overlay's colour, (1, 0.75, 0.1) linear, as sRGB bytes.
    let overlay = |px: &[u8]| px.chunks(4).filter(|p| p[0] >= 250 && (220..=230).contains(&p[1]) && (84..=94).contains(&p[2])).count();
    for (tonemap_subpass, msaa) in [(false, 1), (false, 4), (true, 1)] {
        let settings = RenderSettings { width: 160, height: 90, tonemap_subpass, msaa, ..RenderSettings::default() };
        let mut r = ForwardRenderer::new(&ctx, &scene, &settings).expect("renderer");
        assert_eq!(r.config().one_subpass, !tonemap_subpass, "the frame shape under test");
        let plain = r.render(&scene).expect("render").ldr_rgba8;
        assert!(!r.probe_boxes());
        r.set_probe_boxes(&scene, true).expect("boxes on");
        assert!(r.probe_boxes());
        let boxed = r.render(&scene).expect("render").ldr_rgba8;
        r.set_probe_boxes(&scene, false).expect("boxes off");
        assert!(!r.probe_boxes(), "off means no overlay object");
        let again = r.render(&scene).expect("render").ldr_rgba8;
        let (n_plain, n_boxed) = (overlay(&plain), overlay(&boxed));
        eprintln!("tone-map subpass {tonemap_subpass}, msaa {msaa}: overlay-coloured pixels: {n_plain} without the boxes, {n_boxed} with");
        assert!(n_boxed > 50 && n_plain < 5, "{n_plain} vs {n_boxed}");
        assert_eq!(plain, again, "turning the boxes off restores the plain frame");
        drop(r);
        assert_eq!(ctx.debug_log().error_count(), 0, "{:?}", ctx.debug_log().messages());
    }
}

//! `refllab profile` on lavapipe: the files it writes, per-pass timestamps,
//! pruning visible in the metadata, usage errors, and the suite's shape.

use crate::common;
use common::*;

use refllab::profile::report;

fn profile(args: &[&str], tag: &str) -> refllab::profile::ProfileRun {
    let out = out_dir();
    let json = out.join(format!("profile-{tag}.json"));
    let _ = std::fs::remove_file(&json);
    let o = run(refllab().args(["profile", "--size", "96x54", "--frames", "6", "--warmup", "2", "--json"]).arg(&json).args(args));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    report::load_json(&json).expect("the JSON parses back")
}

#[test]
fn every_frame_has_timestamped_passes_and_the_files_are_complete() {
    let out = out_dir();
    let (csv, png) = (out.join("profile.csv"), out.join("profile.png"));
    let run = profile(&["--csv", csv.to_str().expect("utf-8"), "--plot", png.to_str().expect("utf-8"), "--plot-size", "640x240"], "full");
    assert_eq!(run.frames.len(), 6);
    assert_eq!(run.meta.warmup, 2);
    for f in &run.frames {
        assert!(!f.passes.is_empty(), "frame {} has no pass timings", f.index);
        for p in &f.passes {
            assert!(p.gpu_ms > 0.0 && p.gpu_ms.is_finite(), "frame {} pass {}: {}", f.index, p.name, p.gpu_ms);
        }
        assert!(f.gpu_total_ms.is_some_and(|t| t > 0.0));
    }
    // Frame indices are the measured frames, after the warm-up, in order.
    assert!(run.frames.windows(2).all(|w| w[1].index == w[0].index + 1) && run.frames[0].index == 2);
    let csv_text = std::fs::read_to_string(&csv).expect("csv");
    assert_eq!(csv_text.lines().count(), 7, "a header and six rows");
    let img = image::open(&png).expect("a valid PNG");
    assert_eq!((img.width(), img.height()), (640, 240));
}

/// The count `key:N` in a profile's features, which the renderer reports
/// from its own objects (probe cubes, probe descriptor sets, set layouts,
/// pipelines, descriptor sets), not from the settings.
fn count(features: &[String], key: &str) -> usize {
    let v = features.iter().find_map(|f| f.strip_prefix(key)?.strip_prefix(':')).unwrap_or_else(|| panic!("no {key} in {features:?}"));
    v.parse().unwrap_or_else(|_| panic!("{key}:{v} is not a count"))
}

/// Whether the run built nothing for reflections: no probe cube, no probe
/// set, no probe set layout in the mesh pipelines' layout (frame and
/// material sets only), and only the two per-frame and the tone map's
/// descriptor sets.
fn pruned(features: &[String]) -> bool {
    let c = |k| count(features, k);
    c("probes") == 0 && c("probe_sets") == 0 && c("set_layouts") == 2 && c("descriptor_sets") == 3
}

#[test]
fn pruned_features_do_not_appear() {
    let off = profile(&["--reflections", "off"], "off");
    assert!(off.meta.features.iter().any(|f| f == "reflections:off"), "{:?}", off.meta.features);
    assert!(pruned(&off.meta.features), "reflections off built reflection resources: {:?}", off.meta.features);
    assert!(!off.meta.features.iter().any(|f| f.starts_with("prefilter:")), "{:?}", off.meta.features);
    // The control: with reflections the same check must fail, on the counts
    // the renderer reports (measured: probes 1, probe_sets 1, set_layouts 3,
    // descriptor_sets 4; off: 0, 0, 2, 3).
    let local = profile(&["--reflections", "local", "--dynamic", "off"], "local");
    assert!(!pruned(&local.meta.features), "{:?}", local.meta.features);
    assert_eq!(count(&local.meta.features, "probes"), 1, "{:?}", local.meta.features);
    assert_eq!(count(&local.meta.features, "set_layouts"), 3, "{:?}", local.meta.features);
    assert!(count(&local.meta.features, "pipelines") >= 1, "{:?}", local.meta.features);
    assert_eq!(count(&local.meta.features, "dynamic_images"), 0, "{:?}", local.meta.features);
    assert!(local.meta.features.iter().any(|f| f == "dynamic:none (--dynamic off)"), "{:?}", local.meta.features);
    // With the dynamic passes (the default): their set layout, images (planar
    // colour and depth, the dynamic cube and its depth) and pipelines, and their rows.
    let dynamic = profile(&[], "dynamic");
    let f = &dynamic.meta.features;
    assert_eq!((count(f, "set_layouts"), count(f, "dynamic_images")), (4, 4), "{f:?}");
    let all = "dynamic:planar+dynamic cube+dynamic cube mips+forward";
    assert!(count(f, "dynamic_pipelines") >= 1 && f.iter().any(|x| x == all), "{f:?}");
    assert!(f.iter().any(|x| x == "dynamic_cube:one-face"), "{f:?}");
    let rows = ["planar", "dynamic cube", "dynamic cube mips", "forward"];
    assert!(dynamic.frames.iter().all(|fr| fr.passes.iter().map(|p| p.name.as_str()).eq(rows)));
    // Without the cube: the planar pass alone, and the features say why.
    let no_cube = profile(&["--dynamic-cube", "off"], "nocube");
    let f = &no_cube.meta.features;
    assert_eq!(count(f, "dynamic_images"), 2, "{f:?}");
    assert!(f.iter().any(|x| x == "dynamic_cube:none (--dynamic-cube off)"), "{f:?}");
    // The compare view reads both files back.
    let out = out_dir();
    let o = run(refllab().args(["profile", "--compare"]).arg(out.join("profile-off.json")).arg(out.join("profile-local.json")));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("forward"), "{}", text(&o));
}

#[test]
fn zero_frames_or_size_is_a_usage_error() {
    for args in [&["profile", "--frames", "0"][..], &["profile", "--size", "0x0"], &["profile", "--preset", "nexus7"]] {
        let o = run(refllab().args(args));
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
}

#[test]
fn the_suite_measures_each_mode_against_the_floor() {
    let ctx = refllab::vk::Context::new(&refllab::vk::ContextOptions::default()).expect("lavapipe");
    let scene = refllab::load_scene(None).expect("room");
    let s = refllab::bench::suite(&ctx, &scene, 1, 3, &[(64, 36)]).expect("suite");
    assert_eq!(s.rows.len(), 4);
    for r in &s.rows {
        assert!(r.floor_ms > 0.0 && r.median_ms > 0.0 && r.ratio_to_floor.is_finite(), "{r:?}");
        assert!(r.main_pass_ms.is_some(), "{r:?}");
        // The floor took a turn beside every round of every mode (3 frames: 2 rounds).
        let [q1, m, q3] = r.ratio_paired.unwrap_or_else(|| panic!("no paired ratio: {r:?}"));
        assert!(q1 > 0.0 && q1 <= m && m <= q3 && q3.is_finite(), "{r:?}");
        // Only the last configuration (local, dynamic on) runs the dynamic passes.
        let last = std::ptr::eq(r, &s.rows[3]);
        assert_eq!((r.dynamic, r.dynamic_pass_ms.is_some_and(|d| d > 0.0)), (Some(last), last), "{r:?}");
    }
    assert!(
        refllab::profile::print_suite(&s).contains("dynamic pass 64x36 reflections local dynamic"),
        "{}",
        refllab::profile::print_suite(&s)
    );
    assert!(s.bake_ms.is_some_and(|b| b > 0.0));
    assert!(refllab::profile::print_suite(&s).contains("64x36"));
}

/// A tablet's run read against a lavapipe run: the tablet's JSON is the
/// lavapipe one with the metadata an Android device writes (its GPU, driver
/// and `os`), since no device is reachable here. The comparison names both
/// devices and the Android version and says the devices differ; the control,
/// lavapipe against itself, says neither.
#[test]
fn a_device_run_compares_against_a_lavapipe_run() {
    let out = out_dir();
    let lavapipe = out.join("profile-lavapipe-vs-device.json");
    profile(&["--reflections", "off"], "lavapipe-vs-device");
    let mut device: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&lavapipe).expect("json")).expect("parses");
    device["meta"]["device"] = "Mali-G710".into();
    device["meta"]["driver"] = "Mali r44p0 (Vulkan 1.3)".into();
    device["meta"]["os"] = "Android 14 (API 34, build UP1A.231005.007)".into();
    let tablet = out.join("profile-tablet.json");
    std::fs::write(&tablet, serde_json::to_string(&device).expect("json")).expect("write");
    let compare = |b: &std::path::Path| {
        let o = run(refllab().args(["profile", "--compare"]).arg(&lavapipe).arg(b));
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let c = compare(&tablet);
    assert!(c.lines().any(|l| l.starts_with("A: ") && l.contains("llvmpipe")), "{c}");
    assert!(c.lines().any(|l| l.starts_with("B: ") && l.contains("Mali-G710") && l.contains("Android 14 (API 34")), "{c}");
    assert!(c.contains("note: devices or drivers differ"), "{c}");
    let control = compare(&lavapipe);
    assert!(!control.contains("Android") && !control.contains("differ"), "{control}");
}

#[test]
fn the_breakdown_names_every_variant_and_its_draws_add_up() {
    let ctx = refllab::vk::Context::new(&refllab::vk::ContextOptions::default()).expect("lavapipe");
    let scene = refllab::load_scene(None).expect("room");
    let settings = refllab::render::RenderSettings { width: 64, height: 36, ..Default::default() };
    let b = refllab::breakdown::breakdown(&ctx, &scene, &settings, 1, 4).expect("breakdown");
    let groups = refllab::breakdown::variant_groups(&scene);
    assert_eq!(b.variants.len(), groups.len());
    let draws: usize = b.variants.iter().map(|v| v.draws).sum();
    assert_eq!(draws, refllab::passes::forward::draw_list(&scene, 0.0, &|_, _| false).len());
    assert!(b.frame_ms > 0.0 && b.empty_ms > 0.0 && b.floor_ms > 0.0, "{b:?}");
    // Pipeline statistics on lavapipe: the whole frame covers every pixel
    // of the closed room at least once, the empty frame none.
    assert!(b.overdraw.is_some_and(|o| o >= 1.0), "{b:?}");
    // Past the depth test, sorted front to back: every pixel of the closed
    // room about once, and never more than the invocations.
    assert!(b.shaded.zip(b.overdraw).is_some_and(|(s, o)| s > 0.9 && s <= o), "{b:?}");
    let table = b.table();
    assert!(table.contains("past the depth test"), "{table}");
    assert!(table.contains("base+normal opaque") && table.contains("empty pass"), "{table}");
}

/// A variant that holds every draw (the peer room has one) is what the frame
/// loses against the empty frame: a scene without it would be empty, and
/// take the two-subpass shape, whose tone-map triangle then read as "the
/// rest" (0.67 floors of the peer room at 720p).
#[test]
fn a_variant_of_every_draw_is_measured_against_the_empty_frame() {
    let ctx = refllab::vk::Context::new(&refllab::vk::ContextOptions::default()).expect("lavapipe");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/peer_room/room.gltf");
    let scene = refllab::load_scene(Some(&path)).expect("peer room");
    let settings = refllab::render::RenderSettings { width: 64, height: 36, ..Default::default() };
    let b = refllab::breakdown::breakdown(&ctx, &scene, &settings, 1, 4).expect("breakdown");
    assert_eq!(b.variants.len(), 1, "{b:?}");
    assert_eq!(b.variants[0].ms, b.frame_ms - b.empty_ms, "{b:?}");
    assert!(b.rest_ms().abs() < 1e-9, "{}", b.table());
}

/// The breakdown's empty frame (`render_frames_without_draws`) is the whole
/// frame's passes with no draw in them: the same passes (the planar and
/// dynamic-cube passes included), still one subpass, and not a fragment
/// shaded; the frames after it draw again. (A scene emptied of its instances
/// ran no dynamic passes and shaded every pixel in the tone-map subpass.)
#[test]
fn a_frame_without_draws_runs_the_same_passes_and_shades_nothing() {
    let ctx = refllab::vk::Context::new(&refllab::vk::ContextOptions::default()).expect("lavapipe");
    let scene = refllab::load_scene(None).expect("room");
    let settings = refllab::render::RenderSettings { width: 64, height: 36, frames: 2, ..Default::default() };
    let mut r = refllab::vk::ForwardRenderer::new(&ctx, &scene, &settings).expect("renderer");
    let fragments = |frames: &[refllab::render::FrameStats]| frames.iter().map(|f| f.fragments).collect::<Vec<_>>();
    let drawn = r.render_frames(&scene, 2).expect("frames");
    let passes = r.last_frame_passes();
    assert_eq!(passes, ["planar", "dynamic cube", "dynamic cube mips", "forward"]);
    assert!(drawn.iter().all(|f| f.fragments.is_some_and(|n| n >= 64 * 36)), "{:?}", fragments(&drawn));
    let empty = r.render_frames_without_draws(&scene, 2).expect("frames");
    assert_eq!(r.last_frame_passes(), passes);
    assert!(r.desc.name.contains("one subpass"), "{}", r.desc.name);
    assert!(empty.iter().all(|f| f.fragments == Some(0)), "{:?}", fragments(&empty));
    let again = r.render_frames(&scene, 2).expect("frames");
    assert_eq!(fragments(&again), fragments(&drawn));
}

/// The rows of the bandwidth table `refllab profile` prints, with their
/// tiler MiB per frame.
fn bandwidth_rows(args: &[&str]) -> Vec<(String, f64)> {
    let o = run(refllab().args(["profile", "--size", "96x54", "--frames", "2", "--warmup", "1"]).args(args));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    let table = stdout.lines().skip_while(|l| !l.starts_with("bandwidth")).skip(1);
    let rows = table.take_while(|l| !l.starts_with("total")).map(|l| {
        let cols: Vec<&str> = l.split_whitespace().collect();
        let mib: f64 = cols[cols.len() - 4].parse().unwrap_or_else(|_| panic!("{l}"));
        (cols[..cols.len() - 4].join(" "), mib)
    });
    rows.collect()
}

/// The bandwidth model reads the frame the renderer records: the dynamic
/// passes are rows of it when they run, and absent when they are pruned;
/// the planar row counts the part of the image the planar reach rendered.
#[test]
fn the_bandwidth_model_lists_the_dynamic_passes_it_records() {
    let on = bandwidth_rows(&[]);
    let names: Vec<&str> = on.iter().map(|r| r.0.as_str()).collect();
    assert_eq!(names, ["planar", "dynamic cube", "forward"], "{on:?}");
    assert!(on.iter().all(|r| r.1 > 0.0), "{on:?}");
    // Six faces a frame store six times what one face does.
    let every = bandwidth_rows(&["--dynamic-cube", "every-frame"]);
    let (one, six) = (on[1].1, every[1].1);
    assert!((six / one - 6.0).abs() < 0.5, "one face {one} MiB, six faces {six} MiB");
    // The planar row is the share of its image the planar reach rendered:
    // 48.6% at 96×54 (the reach's margins are wide next to a 48×27 image).
    let full = bandwidth_rows(&["--dynamic-area", "full"]);
    assert!(on[0].1 < full[0].1, "planar reach {} MiB, whole image {} MiB", on[0].1, full[0].1);
    let off = bandwidth_rows(&["--dynamic", "off"]);
    assert_eq!(off.iter().map(|r| r.0.as_str()).collect::<Vec<_>>(), ["forward"], "{off:?}");
}

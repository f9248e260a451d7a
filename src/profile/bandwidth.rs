//! The tiler bandwidth model: framebuffer bytes per frame that a pass would
//! move to and from external memory, computed from its
//! [`RenderPassDesc`] alone.
//!
//! Why a model: on a Mali-class tiler, external-memory bandwidth (and the
//! power it costs) is decided by the attachments' load and store ops, not by
//! the draws, and it cannot be measured on lavapipe or a desktop GPU. Arm's
//! guidance puts the scale in view: one 32-bit colour store per frame at the
//! Nexus 10's 2560×1600 is 2560·1600·4 = 16.4 MB (15.6 MiB), 983 MB/s at
//! 60 fps, before anything is read. These numbers are **estimates for
//! Mali-class tilers, not measurements**; [`BandwidthEstimate::label`] says
//! so wherever they are printed.
//!
//! Per attachment, with `px = width·height`, `bpp` its format's bytes per
//! pixel, `s` its sample count and `v` the pass's views (multiview layers):
//!
//! **Tiler** (everything between load and store stays in tile memory):
//! - load: `LOAD` reads `px·bpp·s·v` into the tile; `CLEAR` and `DONT_CARE`
//!   read nothing;
//! - store: `STORE` writes `px·bpp·s·v`: a stored multisampled attachment
//!   writes every sample, a resolve attachment is single-sample so its store
//!   is `px·bpp·v`; `DONT_CARE` (transient) writes nothing. A resolve into a
//!   transient attachment costs nothing: it happens on tile.
//!
//! **Immediate mode** (every access goes to memory; 1× overdraw, i.e. each
//! pixel shaded once per subpass that uses the attachment; opaque, no
//! blending), per use, times `v`:
//! - `CLEAR`: one write of every sample, `px·bpp·s`; `LOAD`: nothing extra
//!   (the contents are already in memory and are read when used);
//! - as a colour attachment of a subpass: one write, `px·bpp·s`;
//! - as the depth attachment of a subpass: one read (the test) and one write,
//!   `2·px·bpp·s`;
//! - as an input attachment: one read, `px·bpp·s`;
//! - as a resolve target: the resolve reads every sample of the source
//!   (`px·bpp_src·s_src`) and writes one, `px·bpp`;
//! - store ops are free (the writes already went to memory) and transience
//!   saves nothing.
//!
//! Neither side counts texture sampling, vertex and index fetch, uniforms,
//! the tiler's polygon lists, framebuffer compression (AFBC), caches, or
//! overdraw beyond 1×; the point is the difference the load/store discipline
//! makes, not an absolute figure.

use crate::passes::desc::{LoadOp, RenderPassDesc, StoreOp};
use crate::passes::graph::FrameGraph;

/// The rate the per-second figures assume.
pub const REFERENCE_FPS: f64 = 60.0;

const MIB: f64 = 1024.0 * 1024.0;

/// Framebuffer bytes per frame, tiler and immediate-mode estimates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BandwidthEstimate {
    pub tiler_bytes: u64,
    pub immediate_bytes: u64,
}

impl BandwidthEstimate {
    pub fn tiler_mib_per_frame(&self) -> f64 {
        self.tiler_bytes as f64 / MIB
    }
    pub fn immediate_mib_per_frame(&self) -> f64 {
        self.immediate_bytes as f64 / MIB
    }
    /// At [`REFERENCE_FPS`].
    pub fn tiler_mib_per_s(&self) -> f64 {
        self.tiler_mib_per_frame() * REFERENCE_FPS
    }
    /// At [`REFERENCE_FPS`].
    pub fn immediate_mib_per_s(&self) -> f64 {
        self.immediate_mib_per_frame() * REFERENCE_FPS
    }
    /// What these numbers are, to print next to them.
    pub fn label() -> &'static str {
        "estimated framebuffer traffic for a Mali-class tiler (load/store ops) vs an immediate-mode GPU at 1x overdraw; \
         a model, not a measurement"
    }
}

impl std::ops::Add for BandwidthEstimate {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        BandwidthEstimate { tiler_bytes: self.tiler_bytes + o.tiler_bytes, immediate_bytes: self.immediate_bytes + o.immediate_bytes }
    }
}

impl std::iter::Sum for BandwidthEstimate {
    fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
        iter.fold(Self::default(), |a, b| a + b)
    }
}

/// The estimate for one execution of `desc` at `width`×`height` (see the
/// module docs for the model).
pub fn estimate_pass(desc: &RenderPassDesc, width: u32, height: u32) -> BandwidthEstimate {
    let px = u64::from(width) * u64::from(height) * u64::from(desc.views.max(1));
    let full = |i: usize| {
        let a = &desc.attachments[i];
        px * u64::from(a.format.bytes_per_pixel()) * u64::from(a.samples.max(1))
    };
    let mut tiler = 0;
    let mut immediate = 0;
    for (i, a) in desc.attachments.iter().enumerate() {
        if a.load == LoadOp::Load {
            tiler += full(i);
        }
        if a.store == StoreOp::Store {
            tiler += full(i);
        }
        if a.load == LoadOp::Clear {
            immediate += full(i);
        }
    }
    for s in &desc.subpasses {
        immediate += s.colors.iter().map(|&c| full(c)).sum::<u64>();
        immediate += s.depth.map_or(0, |d| 2 * full(d));
        immediate += s.inputs.iter().map(|&i| full(i)).sum::<u64>();
        for (&c, r) in s.colors.iter().zip(&s.resolves) {
            if let Some(r) = *r {
                immediate += full(c) + full(r);
            }
        }
    }
    BandwidthEstimate { tiler_bytes: tiler, immediate_bytes: immediate }
}

/// One pass of a frame for [`breakdown`]: its description, extent and how
/// many times it runs per frame (e.g. one per mip and face of a prefilter).
#[derive(Clone, Copy, Debug)]
pub struct PassUse<'a> {
    pub desc: &'a RenderPassDesc,
    pub width: u32,
    pub height: u32,
    pub count: u32,
}

/// Per pass (named by its description) and the frame's total.
pub fn breakdown(passes: &[PassUse<'_>]) -> (Vec<(String, BandwidthEstimate)>, BandwidthEstimate) {
    let rows: Vec<(String, BandwidthEstimate)> = passes
        .iter()
        .map(|p| {
            let e = estimate_pass(p.desc, p.width, p.height);
            let n = u64::from(p.count);
            (p.desc.name.to_string(), BandwidthEstimate { tiler_bytes: e.tiler_bytes * n, immediate_bytes: e.immediate_bytes * n })
        })
        .collect();
    let total = rows.iter().map(|r| r.1).sum();
    (rows, total)
}

/// [`breakdown`] of a frame graph's render passes at a frame of
/// `width`×`height` (each pass at its step's scale): the model reads the
/// same list the renderer records. Rows are named by step.
pub fn frame_breakdown(graph: &FrameGraph, width: u32, height: u32) -> (Vec<(String, BandwidthEstimate)>, BandwidthEstimate) {
    let scaled = |v: u32, s: f32| ((v as f32 * s).round() as u32).max(1);
    let rows: Vec<(String, BandwidthEstimate)> = graph
        .render_passes()
        .map(|(step, desc)| (step.name.to_string(), estimate_pass(desc, scaled(width, step.scale), scaled(height, step.scale))))
        .collect();
    let total = rows.iter().map(|r| r.1).sum();
    (rows, total)
}

/// Scale the row named `pass` by `share` (the part of its area a frame
/// renders on average: the planar reach) and return the new total.
pub fn scale_pass(rows: &mut [(String, BandwidthEstimate)], pass: &str, share: f64) -> BandwidthEstimate {
    let s = |b: u64| (b as f64 * share.clamp(0.0, 1.0)).round() as u64;
    for (_, e) in rows.iter_mut().filter(|(n, _)| n == pass) {
        *e = BandwidthEstimate { tiler_bytes: s(e.tiler_bytes), immediate_bytes: s(e.immediate_bytes) };
    }
    rows.iter().map(|r| r.1).sum()
}

/// A table of [`breakdown`]'s result in MiB/frame and MiB/s at 60 fps, with
/// the estimate label on top.
pub fn print_bandwidth(rows: &[(String, BandwidthEstimate)], total: &BandwidthEstimate) -> String {
    use std::fmt::Write as _;
    let w = rows.iter().map(|r| r.0.chars().count()).chain([14]).max().unwrap_or(14);
    let mut out = format!("{}\n", BandwidthEstimate::label());
    let _ = writeln!(out, "{:<w$} {:>14} {:>14} {:>14} {:>14}", "bandwidth", "tiler MiB/f", "tiler MiB/s", "immed. MiB/f", "immed. MiB/s");
    for (name, e) in rows.iter().map(|(n, e)| (n.as_str(), e)).chain([("total", total)]) {
        let _ = writeln!(
            out,
            "{name:<w$} {:>14.3} {:>14.1} {:>14.3} {:>14.1}",
            e.tiler_mib_per_frame(),
            e.tiler_mib_per_s(),
            e.immediate_mib_per_frame(),
            e.immediate_mib_per_s()
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_a_pass_scales_its_row_and_the_total() {
        let e = |b: u64| BandwidthEstimate { tiler_bytes: b, immediate_bytes: 4 * b };
        let mut rows = vec![("planar".to_string(), e(1000)), ("forward".to_string(), e(3000))];
        let total = scale_pass(&mut rows, "planar", 0.25);
        assert_eq!(rows[0].1, e(250));
        assert_eq!(rows[1].1, e(3000));
        assert_eq!(total, e(3250));
        // No such pass: nothing moves.
        assert_eq!(scale_pass(&mut rows, "dynamic cube", 0.5), e(3250));
    }
    use crate::passes::desc::{AttachmentDesc, Consumer, Format, SubpassDesc};
    use crate::passes::forward::{ForwardConfig, forward_pass};

    fn forward(msaa: u32, hdr_readback: bool) -> RenderPassDesc {
        forward_shaped(msaa, hdr_readback, false)
    }

    fn forward_shaped(msaa: u32, hdr_readback: bool, one_subpass: bool) -> RenderPassDesc {
        forward_pass(&ForwardConfig {
            msaa,
            hdr_format: Format::B10G11R11Float,
            depth_format: Format::Depth32Float,
            output_format: Format::Rgba8Srgb,
            output_consumer: Consumer::Readback,
            hdr_readback,
            one_subpass,
        })
        .0
    }

    #[test]
    fn the_one_subpass_frame_has_no_hdr_traffic() {
        for msaa in [1, 4] {
            let two = estimate_pass(&forward(msaa, false), 1280, 720);
            let one = estimate_pass(&forward_shaped(msaa, false, true), 1280, 720);
            // A tiler stores the output alone either way ...
            assert_eq!(one.tiler_bytes, two.tiler_bytes);
            // ... while immediate mode loses the HDR clear, write and input read.
            let px = 1280 * 720;
            let expected = if msaa == 1 {
                // Output clear 4 + write 4, depth clear 4 + test 4 + write 4.
                20 * px
            } else {
                // MSAA colour clear 16 + write 16, resolve reads 16 + writes 4, depth ×4: 48.
                100 * px
            };
            assert_eq!(one.immediate_bytes, expected, "msaa {msaa}");
            assert!(one.immediate_bytes < two.immediate_bytes);
        }
    }

    #[test]
    fn forward_pass_at_720p_by_hand() {
        let e = estimate_pass(&forward(1, false), 1280, 720);
        // Only the RGBA8 output is stored: 1280·720·4 bytes.
        assert_eq!(e.tiler_bytes, 1280 * 720 * 4);
        assert_eq!(e.tiler_mib_per_frame(), 3.515625);
        assert_eq!(e.tiler_mib_per_s(), 210.9375);
        // Immediate mode, bytes per pixel: HDR clear 4 + write 4 + input read 4,
        // depth clear 4 + test 4 + write 4, output write 4 = 28.
        assert_eq!(e.immediate_bytes, 1280 * 720 * 28);
        // Storing the HDR image for readback adds its 4 bytes per pixel on a tiler only.
        let r = estimate_pass(&forward(1, true), 1280, 720);
        assert_eq!((r.tiler_bytes, r.immediate_bytes), (1280 * 720 * 8, e.immediate_bytes));
    }

    #[test]
    fn msaa_stays_on_tile() {
        let e = estimate_pass(&forward(4, false), 1280, 720);
        assert_eq!(e.tiler_bytes, 1280 * 720 * 4);
        // hdr msaa clear 16 + write 16, resolve reads 16 + writes 4, resolved
        // input read 4, depth ×4 clear 16 + test 16 + write 16, output 4 = 108.
        assert_eq!(e.immediate_bytes, 1280 * 720 * 108);
    }

    #[test]
    fn load_and_multisampled_store_with_multiview() {
        let a = AttachmentDesc {
            name: "old",
            format: Format::Rgba16Float,
            samples: 4,
            load: LoadOp::Load,
            store: StoreOp::Store,
            transient: false,
            consumer: Consumer::Sampled,
        };
        let desc = RenderPassDesc {
            name: "test",
            attachments: vec![a],
            subpasses: vec![SubpassDesc { name: "s", colors: vec![0], resolves: vec![None], inputs: vec![], depth: None }],
            views: 6,
        };
        let e = estimate_pass(&desc, 10, 10);
        // Load and store: 100 px · 8 B · 4 samples · 6 views each.
        assert_eq!(e.tiler_bytes, 2 * 100 * 8 * 4 * 6);
        // Immediate: one colour write; LOAD and STORE add nothing.
        assert_eq!(e.immediate_bytes, 100 * 8 * 4 * 6);
        let (rows, total) =
            breakdown(&[PassUse { desc: &desc, width: 10, height: 10, count: 3 }, PassUse { desc: &desc, width: 5, height: 2, count: 1 }]);
        assert_eq!(rows[0].1.tiler_bytes, 3 * e.tiler_bytes);
        // The 5×2 use is a tenth of the 10×10 one.
        assert_eq!(total.tiler_bytes, 3 * e.tiler_bytes + e.tiler_bytes / 10);
        let t = print_bandwidth(&rows, &total);
        assert!(t.starts_with(BandwidthEstimate::label()) && t.contains("not a measurement"), "{t}");
        assert!(t.lines().any(|l| l.starts_with("total")), "{t}");
    }

    #[test]
    fn the_frame_breakdown_scales_each_step() {
        use crate::passes::graph::{FrameGraph, Step};
        let main = crate::passes::forward::main_step(forward(1, false), false);
        let mut half = Step::from_desc(forward(1, false), &[], 0.5);
        half.name = "half";
        let g = FrameGraph::build(vec![half, main], &[]).unwrap();
        let (rows, total) = frame_breakdown(&g, 1280, 720);
        let full = estimate_pass(&forward(1, false), 1280, 720);
        assert_eq!(rows.iter().map(|r| r.0.as_str()).collect::<Vec<_>>(), vec!["half", "forward"]);
        assert_eq!(rows[0].1, estimate_pass(&forward(1, false), 640, 360));
        assert_eq!(rows[1].1, full);
        assert_eq!(total.tiler_bytes, full.tiler_bytes + full.tiler_bytes / 4);
    }

    #[test]
    fn arm_reference_figure() {
        // One 32-bit store at 2560×1600: 16.4 MB per frame, 983 MB/s at 60 fps.
        let e = estimate_pass(&forward(1, false), 2560, 1600);
        assert_eq!(e.tiler_bytes, 16_384_000);
        assert_eq!((e.tiler_bytes as f64 * REFERENCE_FPS / 1e6).round(), 983.0);
    }
}

//! `--plot FILE.png`: frame time per frame, with the GPU passes stacked
//! under the frame-time line, next to the frame-time distribution.
//!
//! Drawn with plotters' bitmap backend into a memory buffer, encoded as PNG
//! with the `image` crate and written with [`write_atomic`], so an
//! interrupted run never leaves half a PNG.
//!
//! **Text without fonts.** plotters draws text only through its `ttf`
//! feature (font-kit: fontconfig and system fonts, absent on a bare CI
//! machine or a phone) or `ab_glyph` (a font file we would have to ship);
//! with neither, any text it draws panics. So plotters draws only shapes
//! here (no caption, no mesh labels), and every label is blitted afterwards
//! from the public-domain 8×8 bitmap font of the `font8x8` crate (ASCII;
//! anything else prints as `?`), at the pixel positions plotters' coordinate
//! mapping gives.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::report::write_atomic;
use super::stats::{ProfileRun, pass_names, pass_time};

const PALETTE: [RGBColor; 8] = [
    RGBColor(66, 133, 244),
    RGBColor(52, 168, 83),
    RGBColor(251, 188, 5),
    RGBColor(171, 71, 188),
    RGBColor(0, 172, 193),
    RGBColor(255, 112, 67),
    RGBColor(158, 157, 36),
    RGBColor(92, 107, 192),
];
const GRID: RGBColor = RGBColor(225, 225, 225);
const TEXT: [u8; 3] = [20, 20, 20];

/// A label to blit once plotters is done with the buffer.
pub(crate) struct Label {
    pub x: i32,
    pub y: i32,
    pub text: String,
    pub rgb: [u8; 3],
    /// Glyphs reaching past this x are left out (a title must not run into
    /// the next panel).
    pub clip: i32,
}

impl Label {
    pub(crate) fn new(x: i32, y: i32, text: impl Into<String>) -> Self {
        Label { x, y, text: text.into(), rgb: TEXT, clip: i32::MAX }
    }
}

pub(crate) fn err<E: std::fmt::Display>(e: E) -> String {
    format!("plot: {e}")
}

/// Finite and non-negative, or 0: what a bar or a line can show.
fn clean(v: f64) -> f64 {
    if v.is_finite() { v.max(0.0) } else { 0.0 }
}

/// About `target` round ticks (1, 2 or 5 × 10^k apart) within [lo, hi], and
/// the decimals their labels need.
pub(crate) fn ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return (vec![lo], 1);
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * mag).find(|s| *s >= raw).unwrap_or(10.0 * mag);
    let decimals = (-step.log10().floor()).clamp(0.0, 4.0) as usize;
    let mut v = Vec::new();
    let mut k = (lo / step).ceil();
    while k * step <= hi + step * 1e-9 && v.len() < 64 {
        v.push(k * step);
        k += 1.0;
    }
    (v, decimals)
}

/// Blit `text` with its top-left corner at (x, y), `scale` pixels per font pixel.
/// An unclipped label that would leave the image is moved back into it
/// first; a clipped one (a title) is cut instead.
pub(crate) fn blit_text(buf: &mut [u8], w: u32, h: u32, l: &Label, scale: i32) {
    let fallback = font8x8::legacy::BASIC_LEGACY[usize::from(b'?')];
    let advance = 8 * scale;
    let x0 = if l.clip == i32::MAX { l.x.min(w as i32 - advance * l.text.chars().count() as i32).max(0) } else { l.x };
    let clip = l.clip.min(w as i32);
    for (k, ch) in l.text.chars().enumerate() {
        if x0 + (k as i32 + 1) * advance > clip {
            break;
        }
        let glyph = font8x8::legacy::BASIC_LEGACY.get(ch as usize).copied().unwrap_or(fallback);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let x = x0 + (k as i32 * 8 + col) * scale + dx;
                        let y = l.y + row as i32 * scale + dy;
                        if (0..w as i32).contains(&x) && (0..h as i32).contains(&y) {
                            let i = (y as usize * w as usize + x as usize) * 3;
                            buf[i..i + 3].copy_from_slice(&l.rgb);
                        }
                    }
                }
            }
        }
    }
}

/// Font metrics at a scale: glyph advance and line height in pixels.
#[derive(Clone, Copy)]
pub(crate) struct Metrics {
    pub scale: i32,
    pub char_w: i32,
    pub line_h: i32,
}

impl Metrics {
    /// 1 font pixel per image pixel, 2 from 1000 pixels high.
    pub(crate) fn for_height(height: u32) -> Self {
        let scale = if height >= 1000 { 2 } else { 1 };
        Metrics { scale, char_w: 8 * scale, line_h: 11 * scale }
    }
}

/// Axes, grid and tick labels of one panel; returns the plot area's pixel rectangle.
pub(crate) fn axes<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    (x0, x1, y1): (f64, f64, f64),
    m: Metrics,
    labels: &mut Vec<Label>,
) -> Result<(i32, i32, i32, i32), String> {
    let (px, py) = chart.plotting_area().get_pixel_range();
    let (yt, yd) = ticks(0.0, y1, ((py.end - py.start) / (3 * m.line_h)).max(2) as usize);
    for &y in &yt {
        chart.draw_series([PathElement::new(vec![(x0, y), (x1, y)], GRID)]).map_err(err)?;
        let (_, yy) = chart.backend_coord(&(x0, y));
        let text = format!("{y:.yd$}");
        labels.push(Label::new(px.start - 4 - m.char_w * text.len() as i32, yy - m.line_h / 2, text));
    }
    // As many x ticks as fit with two characters of space between labels.
    let plot_w = px.end - px.start;
    let mut target = (plot_w / (4 * m.char_w)).max(1) as usize;
    let (xt, xd) = loop {
        let (t, d) = ticks(x0, x1, target);
        let widest = t.iter().map(|x| format!("{x:.d$}").len()).max().unwrap_or(1) as i32 + 2;
        if target == 1 || t.len() as i32 * widest * m.char_w <= plot_w {
            break (t, d);
        }
        target -= 1;
    };
    for &x in &xt {
        let (xx, yy) = chart.backend_coord(&(x, 0.0));
        let text = format!("{x:.xd$}");
        labels.push(Label::new(xx - m.char_w * text.len() as i32 / 2, yy + 4, text));
    }
    chart.draw_series([PathElement::new(vec![(x0, y1), (x0, 0.0), (x1, 0.0)], BLACK)]).map_err(err)?;
    Ok((px.start, px.end, py.start, py.end))
}

/// Render `run` as a `width`×`height` PNG at `path` (see the module docs).
pub fn plot(run: &ProfileRun, path: &std::path::Path, width: u32, height: u32) -> Result<(), String> {
    if !(320..=8192).contains(&width) || !(200..=8192).contains(&height) {
        return Err(format!("plot: size {width}x{height} outside 320x200..8192x8192"));
    }
    if run.frames.is_empty() {
        return Err("plot: no frames to plot".into());
    }
    let mut buf = vec![0u8; width as usize * height as usize * 3];
    let labels = draw(run, &mut buf, width, height)?;
    for l in &labels {
        blit_text(&mut buf, width, height, l, Metrics::for_height(height).scale);
    }
    let mut png = Vec::new();
    image::ImageEncoder::write_image(image::codecs::png::PngEncoder::new(&mut png), &buf, width, height, image::ExtendedColorType::Rgb8)
        .map_err(err)?;
    write_atomic(path, &png).map_err(|e| format!("{}: {e}", path.display()))
}

/// Draw the shapes with plotters and return the labels to blit.
fn draw(run: &ProfileRun, buf: &mut [u8], width: u32, height: u32) -> Result<Vec<Label>, String> {
    let m = Metrics::for_height(height);
    let mut labels = Vec::new();
    let root = BitMapBackend::with_buffer(buf, (width, height)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let split = (width * 64 / 100) as i32;
    let (left, right) = root.split_horizontally(split);

    // Left: per-pass stacks and the frame-time line.
    let names = pass_names(&run.frames);
    let f = &run.frames;
    let x0 = f.first().map_or(0.0, |s| s.index as f64);
    let x1 = f.last().map_or(1.0, |s| s.index as f64).max(x0 + 1.0);
    // cum[j][i]: passes 0..=j of frame i stacked.
    let mut cum: Vec<Vec<f64>> = vec![Vec::with_capacity(f.len()); names.len()];
    for s in f {
        let mut acc = 0.0;
        for (j, n) in names.iter().enumerate() {
            acc += pass_time(s, n).map_or(0.0, clean);
            cum[j].push(acc);
        }
    }
    let ymax = f.iter().map(|s| clean(s.frame_ms)).chain(cum.last().into_iter().flatten().copied()).fold(0.0, f64::max);
    let y1 = if ymax > 0.0 { ymax * 1.1 } else { 1.0 };
    let mut legend: Vec<(String, RGBColor)> = names.iter().enumerate().map(|(i, n)| (n.clone(), PALETTE[i % PALETTE.len()])).collect();
    legend.push(("frame_ms".into(), BLACK));
    // Lay the legend out in lines that fit the panel (at most three).
    let mut rows: Vec<Vec<(i32, String, RGBColor)>> = vec![Vec::new()];
    let mut cursor = 0;
    for (n, c) in legend {
        let item_w = (n.len() as i32 + 3) * m.char_w;
        if cursor > 0 && cursor + item_w > split - 80 {
            rows.push(Vec::new());
            cursor = 0;
        }
        if let Some(r) = rows.last_mut() {
            r.push((cursor, n, c));
        }
        cursor += item_w;
    }
    rows.truncate(3);
    let top = (rows.len() as i32 + 1).max(2) * m.line_h + 8;
    let (margin_left, margin_bottom) = (7 * m.char_w + 8, 2 * m.line_h + 8);
    let mut chart = ChartBuilder::on(&left)
        .margin_top(top)
        .margin_left(margin_left)
        .margin_bottom(margin_bottom)
        .margin_right(12)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(err)?;
    let (pl, pr, _, pb) = axes(&mut chart, (x0, x1, y1), m, &mut labels)?;
    for (j, layer) in cum.iter().enumerate().rev() {
        let pts = f.iter().zip(layer).map(|(s, &y)| (s.index as f64, y));
        chart.draw_series(AreaSeries::new(pts, 0.0, PALETTE[j % PALETTE.len()].mix(0.85).filled())).map_err(err)?;
    }
    chart.draw_series(LineSeries::new(f.iter().map(|s| (s.index as f64, clean(s.frame_ms))), BLACK.stroke_width(1))).map_err(err)?;
    let title = format!("frame time (ms) per frame, GPU passes stacked; {}x{}, {}", run.meta.width, run.meta.height, run.meta.device);
    labels.push(Label { clip: split - 4, ..Label::new(pl, 4, title) });
    for (i, row) in rows.iter().enumerate() {
        let y = 4 + (i as i32 + 1) * m.line_h;
        for (dx, name, c) in row {
            let x = pl + dx;
            root.draw(&Rectangle::new([(x, y), (x + m.char_w - 2, y + m.char_w - 2)], c.filled())).map_err(err)?;
            labels.push(Label::new(x + m.char_w + 4, y, name.clone()));
        }
    }
    labels.push(Label::new((pl + pr) / 2 - 6 * m.char_w, pb + m.line_h + 6, "frame index"));

    // Right: the frame-time distribution.
    histogram(run, &right, m, top, &mut labels)?;
    root.present().map_err(err)?;
    Ok(labels)
}

fn histogram<DB: DrawingBackend>(
    run: &ProfileRun,
    area: &DrawingArea<DB, Shift>,
    m: Metrics,
    top: i32,
    labels: &mut Vec<Label>,
) -> Result<(), String> {
    let v: Vec<f64> = run.frames.iter().map(|f| clean(f.frame_ms)).collect();
    let (mut lo, mut hi) = v.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    if hi - lo < 1e-9 {
        lo = (lo - 0.5).max(0.0);
        hi = lo + 1.0;
    }
    let bins = ((v.len() as f64).sqrt().ceil() as usize).clamp(1, 50);
    let wbin = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for &x in &v {
        counts[(((x - lo) / wbin) as usize).min(bins - 1)] += 1;
    }
    let cmax = counts.iter().copied().max().unwrap_or(1) as f64;
    let y1 = (cmax * 1.15).max(1.0);
    let mut chart = ChartBuilder::on(area)
        .margin_top(top)
        .margin_left(5 * m.char_w + 8)
        .margin_bottom(2 * m.line_h + 8)
        .margin_right(16)
        .build_cartesian_2d(lo..hi, 0.0..y1)
        .map_err(err)?;
    let (pl, pr, _, pb) = axes(&mut chart, (lo, hi, y1), m, labels)?;
    let bars = counts.iter().enumerate().map(|(i, &c)| {
        let a = lo + i as f64 * wbin;
        Rectangle::new([(a, 0.0), (a + wbin, c as f64)], PALETTE[0].mix(0.8).filled())
    });
    chart.draw_series(bars).map_err(err)?;
    let rx = area.get_base_pixel().0 + 4;
    let right_end = rx + area.dim_in_pixel().0 as i32;
    let title = format!("frame_ms distribution, {} frames", v.len());
    labels.push(Label { clip: right_end, ..Label::new(rx, 4, title) });
    let s = &run.summary.frame;
    let mut x = rx;
    for (name, v, c) in [("median", s.median, RGBColor(220, 40, 40)), ("p99", s.p99, RGBColor(240, 140, 0))] {
        chart.draw_series([PathElement::new(vec![(v, 0.0), (v, y1)], c.stroke_width(2))]).map_err(err)?;
        let text = format!("{name} {v:.3} ms");
        let next = x + (text.len() as i32 + 2) * m.char_w;
        labels.push(Label { rgb: [c.0, c.1, c.2], clip: right_end, ..Label::new(x, 4 + m.line_h, text) });
        x = next;
    }
    labels.push(Label::new((pl + pr) / 2 - 4 * m.char_w, pb + m.line_h + 6, "frame ms"));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::stats::tests::{frame, meta};
    use super::*;

    fn run(n: u64) -> ProfileRun {
        let frames = (0..n)
            .map(|i| {
                let t = 4.0 + (i % 7) as f64 * 0.3 + if i % 50 == 49 { 9.0 } else { 0.0 };
                frame(30 + i, t + 1.0, &[("bake", 0.0), ("forward", t * 0.7), ("post", t * 0.2)])
            })
            .collect();
        ProfileRun::new(meta(), frames)
    }

    #[test]
    fn writes_a_png_of_the_requested_size() {
        let dir = std::env::temp_dir().join(format!("refllab-plot-{}", std::process::id()));
        let path = dir.join("plot.png");
        for (n, w, h) in [(300, 1000, 420), (1, 320, 200), (200, 1600, 1000)] {
            plot(&run(n), &path, w, h).unwrap();
            let img = image::open(&path).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), (w, h));
            // Stacks, bars and text were drawn: some of the palette and some dark text.
            assert!(img.pixels().any(|p| p.0 == TEXT), "no text at {w}x{h}");
            assert!(img.pixels().filter(|p| p.0 != [255, 255, 255]).count() > (w * h / 20) as usize);
        }
        assert!(plot(&run(0), &path, 800, 400).is_err());
        assert!(plot(&run(3), &path, 10, 10).is_err());
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, ["plot.png"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn round_ticks() {
        assert_eq!(ticks(0.0, 10.0, 5), (vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0], 0));
        // 0.9 / 4 = 0.225 rounds up to a step of 0.5.
        assert_eq!(ticks(0.0, 0.9, 4), (vec![0.0, 0.5], 1));
        let (t, d) = ticks(2.0, 2.3, 3);
        assert_eq!(t.iter().map(|v| format!("{v:.d$}")).collect::<Vec<_>>(), ["2.0", "2.1", "2.2", "2.3"]);
        assert_eq!(ticks(3.0, 3.0, 4).0, vec![3.0]);
    }
}

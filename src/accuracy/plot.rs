//! `pareto.png`: error (RMSE) against median frame ms on the left, against
//! bake ms on the right; one mark per configuration, the Pareto front drawn
//! as a step line in each panel. Local configurations are blue, local+dyn
//! green, infinite orange, front points filled.
//!
//! Why a log error axis: the local configurations sit near 0.03 and the
//! infinite ones near 0.22, so a linear axis from 0 squeezed every local
//! point into a few pixels. Bake ms spans two decades (a 32² bake against a
//! 512² GGX-256 one), so it is log too; frame ms is linear over its own
//! range (the classes differ by tens of percent, not decades). Marks that
//! would stack share a label ("L128 gauss/ggx16/64/256": one frame-cost
//! class), placed where it collides with nothing ([`super::placement`]).
//!
//! Drawn like the profiler's plot (`profile::plot`): plotters draws shapes
//! only and the labels are blitted from the 8×8 bitmap font, so no font file
//! or fontconfig is needed, and the PNG is written atomically.

use plotters::prelude::*;

use super::Technique;
use super::placement::{Rect, cluster, group_label, place};
use super::report::{Report, Row, pareto_front};
use crate::profile::plot::{Label, Metrics, blit_text, err, ticks};
use crate::profile::report::write_atomic;

const LOCAL: RGBColor = RGBColor(66, 133, 244);
const INFINITE: RGBColor = RGBColor(255, 112, 67);
const DYNAMIC: RGBColor = RGBColor(52, 168, 83);
const FRONT: RGBColor = RGBColor(40, 40, 40);
const GRID: RGBColor = RGBColor(225, 225, 225);
const LEADER: RGBColor = RGBColor(150, 150, 150);
/// A mark's radius in pixels.
const MARK: i32 = 4;

/// Render `report` as a `width` × `height` PNG at `path`.
pub fn plot(report: &Report, path: &std::path::Path, width: u32, height: u32) -> Result<(), String> {
    let (buf, _) = render(report, width, height)?;
    let mut png = Vec::new();
    image::ImageEncoder::write_image(image::codecs::png::PngEncoder::new(&mut png), &buf, width, height, image::ExtendedColorType::Rgb8)
        .map_err(err)?;
    write_atomic(path, &png).map_err(|e| format!("{}: {e}", path.display()))
}

/// The RGB pixels of the plot, and every text label blitted on it (image pixels).
pub(crate) fn render(report: &Report, width: u32, height: u32) -> Result<(Vec<u8>, Vec<Label>), String> {
    if !(400..=8192).contains(&width) || !(200..=8192).contains(&height) {
        return Err(format!("plot: size {width}x{height} outside 400x200..8192x8192"));
    }
    if report.rows.is_empty() {
        return Err("plot: no configurations to plot".into());
    }
    let mut buf = vec![0u8; width as usize * height as usize * 3];
    let m = Metrics::for_height(height);
    let mut labels = Vec::new();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (left, right) = root.split_horizontally((width / 2) as i32);
        let errors: Vec<f64> = report.rows.iter().map(|r| r.error.rmse).collect();
        let frame: Vec<f64> = report.rows.iter().map(|r| r.cost.frame_ms).collect();
        let bake: Vec<f64> = report.rows.iter().map(|r| r.cost.bake_ms).collect();
        let title = format!("RMSE against median frame ms ({}x{}, {})", report.cost_size[0], report.cost_size[1], report.device);
        let frame_axis = Axis::new(&frame, false);
        panel(&left, report, (&frame, frame_axis), &errors, &title, "frame ms (GPU, per frame-cost class)", m, &mut labels)?;
        let bake_axis = Axis::new(&bake, true);
        panel(&right, report, (&bake, bake_axis), &errors, "RMSE against bake ms (once, at load)", "bake ms (log)", m, &mut labels)?;
        root.present().map_err(err)?;
    }
    for l in &labels {
        blit_text(&mut buf, width, height, l, m.scale);
    }
    Ok((buf, labels))
}

/// The pixel box a label's glyphs cover (cut at its clip).
#[cfg(test)]
pub(crate) fn label_box(l: &Label, m: Metrics) -> Rect {
    let w = (l.text.chars().count() as i32 * m.char_w).min(l.clip.saturating_sub(l.x));
    Rect { x: l.x, y: l.y, w, h: 8 * m.scale }
}

/// One axis: linear or log10, over `lo..hi` in data units, and for the
/// error axis a break: the empty log10 range `(a, b)` between two groups
/// of points drawn [`BREAK_SHARE`] of the axis high.
#[derive(Clone, Copy, Debug)]
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
    gap: Option<(f64, f64)>,
}

/// The share of the axis an empty range cut out of it keeps.
const BREAK_SHARE: f64 = 0.06;

impl Axis {
    /// Over `values`' finite (for log, positive) range, padded.
    fn new(values: &[f64], log: bool) -> Self {
        let ok: Vec<f64> = values.iter().copied().filter(|v| v.is_finite() && (!log || *v > 0.0)).collect();
        let lo = ok.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ok.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (1.0, 1.0) };
        if log {
            let (lo, hi) = (lo.max(1e-9), hi.max(1e-9));
            let pad = 10f64.powf(((hi / lo).log10() * 0.06).max(0.05));
            Axis { log, lo: lo / pad, hi: hi * pad, gap: None }
        } else {
            let span = (hi - lo).max(0.05 * hi.abs()).max(1e-6);
            Axis { log, lo: (lo - 0.08 * span).max(0.0), hi: hi + 0.08 * span, gap: None }
        }
    }

    /// A log axis over `values` with the widest empty range between them cut
    /// out where it is over half the axis (the infinite lookup's errors sit
    /// a decade above the local ones, and nothing lies between).
    fn broken(values: &[f64]) -> Self {
        let mut a = Axis::new(values, true);
        let mut l: Vec<f64> = values.iter().copied().filter(|v| v.is_finite() && *v > 0.0).map(f64::log10).collect();
        l.sort_by(f64::total_cmp);
        let span = a.hi.log10() - a.lo.log10();
        let widest = l.windows(2).map(|w| (w[0], w[1])).max_by(|x, y| (x.1 - x.0).total_cmp(&(y.1 - y.0)));
        if let Some((lo, hi)) = widest.filter(|(lo, hi)| hi - lo > 0.5 * span) {
            let pad = 0.06 * (span - (hi - lo));
            a.gap = Some((lo + pad, hi - pad));
        }
        a
    }

    /// A value in the chart's (linear) coordinates.
    fn u(&self, v: f64) -> f64 {
        if !self.log {
            return v;
        }
        let l = v.max(self.lo).log10();
        match self.gap {
            Some((a, b)) => {
                let kept = self.hi.log10() - self.lo.log10() - (b - a);
                let g = BREAK_SHARE * kept / (1.0 - BREAK_SHARE);
                if l <= a {
                    l
                } else if l >= b {
                    l - (b - a) + g
                } else {
                    a + (l - a) / (b - a) * g
                }
            }
            None => l,
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.u(self.lo)..self.u(self.hi)
    }

    /// At most about `target` ticks and their labels (log: 1, 2, 5 × 10^k and denser where they fit).
    fn ticks(&self, target: usize) -> Vec<(f64, String)> {
        if !self.log {
            let (t, d) = ticks(self.lo, self.hi, target);
            return t.into_iter().map(|v| (v, format!("{v:.d$}"))).collect();
        }
        let sets: [&[f64]; 4] = [&[1.0], &[1.0, 2.0, 5.0], &[1.0, 2.0, 3.0, 5.0], &[1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0]];
        let cut = |v: f64| self.gap.is_some_and(|(a, b)| v.log10() > a && v.log10() < b);
        let within = |set: &[f64]| -> Vec<f64> {
            let (k0, k1) = (self.lo.log10().floor() as i32, self.hi.log10().ceil() as i32);
            let all = (k0..=k1).flat_map(|k| set.iter().map(move |m| m * 10f64.powi(k)));
            all.filter(|v| *v >= self.lo && *v <= self.hi && !cut(*v)).collect()
        };
        let mut best = within(sets[0]);
        for set in &sets[1..] {
            let t = within(set);
            if t.len() <= target.max(2) || best.len() < 2 {
                best = t;
            }
        }
        // A part of a broken axis without two ticks gets two at its quarter points, to two digits.
        if let Some((a, b)) = self.gap {
            for (lo, hi) in [(self.lo.log10(), a), (b, self.hi.log10())] {
                if best.iter().filter(|v| (lo..=hi).contains(&v.log10())).count() < 2 {
                    let round = |l: f64| short_number(10f64.powf(l)).parse::<f64>().unwrap_or(10f64.powf(l));
                    best.extend([round(lo + 0.25 * (hi - lo)), round(lo + 0.75 * (hi - lo))]);
                }
            }
            best.sort_by(f64::total_cmp);
            best.dedup();
        }
        best.into_iter().map(|v| (v, short_number(v))).collect()
    }
}

/// `v` with its leading digit or two: 0.02, 0.15, 3, 1500.
fn short_number(v: f64) -> String {
    let d = (1 - v.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.d$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// "local 128 ggx16" as "L128 ggx16".
fn short(r: &Row) -> String {
    r.label.replace("local+dyn ", "D").replace("local ", "L").replace("infinite ", "I")
}

/// One scatter panel of `ys` (log) against `xs`, its front drawn; label positions are the image's pixels.
#[allow(clippy::too_many_arguments)]
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    report: &Report,
    (xs, xa): (&[f64], Axis),
    ys: &[f64],
    title: &str,
    x_name: &str,
    m: Metrics,
    labels: &mut Vec<Label>,
) -> Result<(), String> {
    let ya = Axis::broken(ys);
    let (w, _) = area.dim_in_pixel();
    let mut chart = ChartBuilder::on(area)
        .margin_top(3 * m.line_h + 8)
        .margin_left(6 * m.char_w + 8)
        .margin_bottom(2 * m.line_h + 8)
        .margin_right(16)
        .build_cartesian_2d(xa.range(), ya.range())
        .map_err(err)?;
    let (px, py) = chart.plotting_area().get_pixel_range();
    grid(area, &mut chart, (xa, ya), m, labels)?;
    // The front, as a staircase through its points in cost order.
    let points: Vec<(f64, f64)> = xs.iter().copied().zip(ys.iter().copied()).collect();
    let on = pareto_front(&points);
    let mut front: Vec<(f64, f64)> = points.iter().zip(&on).filter(|(_, f)| **f).map(|(p, _)| (xa.u(p.0), ya.u(p.1))).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut stairs = Vec::new();
    for (i, p) in front.iter().enumerate() {
        if i > 0 {
            stairs.push((p.0, front[i - 1].1));
        }
        stairs.push(*p);
    }
    // The staircase's segments, as boxes the labels keep off.
    let px_stairs: Vec<(i32, i32)> = stairs.iter().map(|p| chart.backend_coord(p)).collect();
    let lines: Vec<Rect> = px_stairs
        .windows(2)
        .map(|w| {
            let (x, y) = (w[0].0.min(w[1].0), w[0].1.min(w[1].1));
            Rect { x: x - 1, y: y - 1, w: (w[0].0 - w[1].0).abs() + 3, h: (w[0].1 - w[1].1).abs() + 3 }
        })
        .collect();
    chart.draw_series([PathElement::new(stairs, FRONT.stroke_width(2))]).map_err(err)?;
    let mut pixels = Vec::with_capacity(points.len());
    for ((r, p), f) in report.rows.iter().zip(&points).zip(&on) {
        let c = match r.config.technique {
            Technique::Local => LOCAL,
            Technique::LocalDynamic => DYNAMIC,
            Technique::Infinite => INFINITE,
        };
        let style = if *f { c.filled() } else { c.stroke_width(2) };
        let u = (xa.u(p.0), ya.u(p.1));
        chart.draw_series([Circle::new(u, MARK as u32, style)]).map_err(err)?;
        pixels.push(chart.backend_coord(&u));
    }
    let plot_box = Rect { x: px.start + 2, y: py.start + 2, w: px.end - px.start - 4, h: py.end - py.start - 4 };
    point_labels(area, report, (&pixels, &on), &lines, plot_box, m, labels)?;
    let right_end = area.get_base_pixel().0 + w as i32 - 4;
    labels.push(Label { clip: right_end, ..Label::new(px.start, 4, title) });
    let key = "blue L: local, green D: local+dyn, orange I: infinite; filled + line: front";
    labels.push(Label { clip: right_end, ..Label::new(px.start, 4 + m.line_h, key) });
    labels.push(Label {
        clip: right_end,
        ..Label::new(px.start, 4 + 2 * m.line_h, "y: RMSE (linear HDR), log scale, the empty range between the groups cut out")
    });
    labels.push(Label::new((px.start + px.end) / 2 - x_name.len() as i32 * m.char_w / 2, py.end + m.line_h + 6, x_name));
    Ok(())
}

/// The marks' labels, one per group of marks that would stack, placed
/// collision-free with a leader line where they moved away (grey, front black).
fn point_labels<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    report: &Report,
    (pixels, on): (&[(i32, i32)], &[bool]),
    lines: &[Rect],
    bounds: Rect,
    m: Metrics,
    labels: &mut Vec<Label>,
) -> Result<(), String> {
    let mark = |p: (i32, i32)| Rect { x: p.0 - MARK - 1, y: p.1 - MARK - 1, w: 2 * MARK + 3, h: 2 * MARK + 3 };
    let mut taken: Vec<Rect> = pixels.iter().map(|&p| mark(p)).chain(lines.iter().copied()).collect();
    let mut groups = cluster(pixels, MARK, 2 * m.line_h);
    // The front's labels first: they get the spots nearest their marks.
    groups.sort_by_key(|g| !g.iter().any(|&i| on[i]));
    let base = area.get_base_pixel();
    for g in groups {
        let names: Vec<String> = g.iter().map(|&i| short(&report.rows[i])).collect();
        let text = group_label(&names.iter().map(String::as_str).collect::<Vec<_>>());
        let hull = g.iter().map(|&i| mark(pixels[i])).reduce(|a, b| {
            let (x, y) = (a.x.min(b.x), a.y.min(b.y));
            Rect { x, y, w: (a.x + a.w).max(b.x + b.w) - x, h: (a.y + a.h).max(b.y + b.h) - y }
        });
        let Some(hull) = hull else { continue };
        let size = (text.chars().count() as i32 * m.char_w, 8 * m.scale);
        let spot = place(hull, size, &bounds, &taken, 40 * m.line_h);
        let rect = match spot {
            Some(p) => {
                if let Some((a, b)) = p.leader {
                    let line = vec![(a.0 - base.0, a.1 - base.1), (b.0 - base.0, b.1 - base.1)];
                    area.draw(&PathElement::new(line, LEADER)).map_err(err)?;
                }
                p.rect
            }
            None => {
                log::warn!("pareto.png: no free spot for the label {text:?}");
                Rect { x: hull.x + hull.w + 3, y: hull.y, w: size.0, h: size.1 }
            }
        };
        taken.push(rect);
        let front = g.iter().any(|&i| on[i]);
        labels.push(Label { rgb: if front { [0, 0, 0] } else { [90, 90, 90] }, ..Label::new(rect.x, rect.y, text) });
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

/// Grid, ticks and their labels, the axes, and the error axis's break.
fn grid<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    chart: &mut Chart<'_, DB>,
    (xa, ya): (Axis, Axis),
    m: Metrics,
    labels: &mut Vec<Label>,
) -> Result<(), String> {
    let (px, py) = chart.plotting_area().get_pixel_range();
    let (x0, x1, y0, y1) = (xa.range().start, xa.range().end, ya.range().start, ya.range().end);
    for (y, text) in ya.ticks(((py.end - py.start) / (2 * m.line_h)).max(2) as usize) {
        chart.draw_series([PathElement::new(vec![(x0, ya.u(y)), (x1, ya.u(y))], GRID)]).map_err(err)?;
        let (_, yy) = chart.backend_coord(&(x0, ya.u(y)));
        labels.push(Label::new(px.start - 4 - m.char_w * text.len() as i32, yy - m.line_h / 2, text));
    }
    // As many x ticks as fit with two characters of space between labels.
    let mut target = ((px.end - px.start) / (6 * m.char_w)).max(2) as usize;
    let xt = loop {
        let t = xa.ticks(target);
        let used: i32 = t.iter().map(|(_, s)| (s.len() as i32 + 2) * m.char_w).sum();
        if target <= 2 || used <= px.end - px.start {
            break t;
        }
        target -= 1;
    };
    for (x, text) in xt {
        chart.draw_series([PathElement::new(vec![(xa.u(x), y0), (xa.u(x), y1)], GRID)]).map_err(err)?;
        let (xx, yy) = chart.backend_coord(&(xa.u(x), y0));
        labels.push(Label::new(xx - m.char_w * text.len() as i32 / 2, yy + 4, text));
    }
    chart.draw_series([PathElement::new(vec![(x0, y1), (x0, y0), (x1, y0)], BLACK)]).map_err(err)?;
    if let Some((a, b)) = ya.gap {
        // The break: a pale band over the cut range, and the axis crossed by two strokes.
        let (lo, hi) = (ya.u(10f64.powf(a)), ya.u(10f64.powf(b)));
        chart.draw_series([Rectangle::new([(x0, lo), (x1, hi)], RGBColor(245, 245, 245).filled())]).map_err(err)?;
        let (bx, by) = chart.backend_coord(&(x0, (lo + hi) / 2.0));
        let base = area.get_base_pixel();
        for d in [-3, 3] {
            let stroke = vec![(bx - 6 - base.0, by + d + 3 - base.1), (bx + 6 - base.0, by + d - 3 - base.1)];
            area.draw(&PathElement::new(stroke, BLACK.stroke_width(2))).map_err(err)?;
        }
    }
    Ok(())
}

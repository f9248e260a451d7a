//! `pareto.png`: error (RMSE) against median frame ms on the left, against
//! bake ms on the right; one mark per configuration, labelled, the Pareto
//! front drawn as a step line in each panel. Local configurations are blue,
//! local+dynamic green, infinite orange, front points filled.
//!
//! Drawn like the profiler's plot (`profile::plot`): plotters draws shapes
//! only and the labels are blitted from the 8×8 bitmap font, so no font file
//! or fontconfig is needed, and the PNG is written atomically.

use plotters::prelude::*;

use super::Technique;
use super::report::{Report, pareto_front};
use crate::profile::plot::{Label, Metrics, axes, blit_text, err};
use crate::profile::report::write_atomic;

const LOCAL: RGBColor = RGBColor(66, 133, 244);
const INFINITE: RGBColor = RGBColor(255, 112, 67);
const DYNAMIC: RGBColor = RGBColor(52, 168, 83);
const FRONT: RGBColor = RGBColor(40, 40, 40);

/// Render `report` as a `width` × `height` PNG at `path`.
pub fn plot(report: &Report, path: &std::path::Path, width: u32, height: u32) -> Result<(), String> {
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
        panel(&left, report, &frame, &errors, &title, "frame ms", m, &mut labels)?;
        panel(&right, report, &bake, &errors, "RMSE against bake ms (once, at load)", "bake ms", m, &mut labels)?;
        root.present().map_err(err)?;
    }
    for l in &labels {
        blit_text(&mut buf, width, height, l, m.scale);
    }
    let mut png = Vec::new();
    image::ImageEncoder::write_image(image::codecs::png::PngEncoder::new(&mut png), &buf, width, height, image::ExtendedColorType::Rgb8)
        .map_err(err)?;
    write_atomic(path, &png).map_err(|e| format!("{}: {e}", path.display()))
}

/// One scatter panel of `ys` against `xs`, its front drawn (label positions are the image's pixels).
#[allow(clippy::too_many_arguments)]
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    report: &Report,
    xs: &[f64],
    ys: &[f64],
    title: &str,
    x_name: &str,
    m: Metrics,
    labels: &mut Vec<Label>,
) -> Result<(), String> {
    let finite = |v: &[f64]| v.iter().copied().filter(|x| x.is_finite()).fold(0.0f64, f64::max);
    let x1 = (finite(xs) * 1.1).max(1e-3);
    let y1 = (finite(ys) * 1.15).max(1e-6);
    let (w, _) = area.dim_in_pixel();
    let mut chart = ChartBuilder::on(area)
        .margin_top(2 * m.line_h + 8)
        .margin_left(7 * m.char_w + 8)
        .margin_bottom(2 * m.line_h + 8)
        .margin_right(16)
        .build_cartesian_2d(0.0..x1, 0.0..y1)
        .map_err(err)?;
    let mut panel_labels = Vec::new();
    let (pl, pr, _, pb) = axes(&mut chart, (0.0, x1, y1), m, &mut panel_labels)?;
    // The front, as a staircase through its points in cost order.
    let points: Vec<(f64, f64)> = xs.iter().copied().zip(ys.iter().copied()).collect();
    let on = pareto_front(&points);
    let mut front: Vec<(f64, f64)> = points.iter().zip(&on).filter(|(_, f)| **f).map(|(p, _)| *p).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut stairs = Vec::new();
    for (i, p) in front.iter().enumerate() {
        if i > 0 {
            stairs.push((p.0, front[i - 1].1));
        }
        stairs.push(*p);
    }
    chart.draw_series([PathElement::new(stairs, FRONT.stroke_width(2))]).map_err(err)?;
    // Labels already placed (x, y, width): a label that would overlap one moves down a line.
    let mut placed: Vec<(i32, i32, i32)> = Vec::new();
    for ((r, p), f) in report.rows.iter().zip(&points).zip(&on) {
        let c = match r.config.technique {
            Technique::Local => LOCAL,
            Technique::LocalDynamic => DYNAMIC,
            Technique::Infinite => INFINITE,
        };
        let style = if *f { c.filled() } else { c.stroke_width(2) };
        chart.draw_series([Circle::new(*p, 4, style)]).map_err(err)?;
        let (px, py) = chart.backend_coord(p);
        // Front points get the full label; the rest a short one, to keep the panel legible.
        let text = if *f { r.label.clone() } else { r.label.replace("local+dyn ", "D").replace("local ", "L").replace("infinite ", "I") };
        let y = free_row(&placed, px + 6, py - m.line_h / 2, text.len() as i32 * m.char_w, m.line_h);
        placed.push((px + 6, y, text.len() as i32 * m.char_w));
        panel_labels.push(Label { rgb: if *f { [0, 0, 0] } else { [90, 90, 90] }, ..Label::new(px + 6, y, text) });
    }
    let right_end = area.get_base_pixel().0 + w as i32 - 4;
    panel_labels.push(Label { clip: right_end, ..Label::new(pl, 4, title) });
    let key = "blue: local, green: local+dyn, orange: infinite; filled + line: front";
    panel_labels.push(Label { clip: right_end, ..Label::new(pl, 4 + m.line_h, key) });
    panel_labels.push(Label::new(pl + 2, pb - 2 * m.line_h, "RMSE (linear HDR)"));
    panel_labels.push(Label::new((pl + pr) / 2 - 4 * m.char_w, pb + m.line_h + 6, x_name));
    labels.extend(panel_labels);
    Ok(())
}

/// The first y at or below `y` (a line at a time, up to six) where a label
/// `w` wide at `x` overlaps none of `placed`.
fn free_row(placed: &[(i32, i32, i32)], x: i32, y: i32, w: i32, line: i32) -> i32 {
    let clash = |y: i32| placed.iter().any(|&(px, py, pw)| (py - y).abs() < line && x < px + pw && px < x + w);
    (0..6).map(|k| y + k * line).find(|&y| !clash(y)).unwrap_or(y)
}

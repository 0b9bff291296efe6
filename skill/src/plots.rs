//! SVG figures: the paper's Fig. 3 (top-view CoM paths), Fig. 4 (the cylinder body model with
//! the CoM), Fig. 5 (momentum over time, contact shaded) and Fig. 6 (force and hand-path fits
//! over the data, and the combined path with the scaled force offsets), and [`sketches`], the
//! drawing of Figs. 8 and 9 (skills on bodies, optimised pushes with targets). Text is laid out with the DejaVu
//! Sans font kept in the repository (`assets/fonts`), so no system font is needed.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::prelude::*;
/// The colour type of [`Sketch`].
pub use plotters::style::RGBColor;
use pushoff_proto::{ConditionSkill, Speed};

use crate::analysis::PushAnalysis;
use crate::error::FileError;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The embedded file is a valid TrueType font; a failure would only lose the labels.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        );
    });
}

fn plot_err(path: &Path) -> impl Fn(String) -> FileError + '_ {
    move |why| FileError::Plot { path: path.to_owned(), why }
}

/// Height of one legend entry, pixels.
const LEGEND_ROW_PX: f64 = 20.0;
/// The legend box's padding and margin, pixels.
const LEGEND_PAD_PX: f64 = 26.0;

/// The series legend, framed, on a light background, in the chart's upper right: in the band
/// [`legend_room`] keeps free of data above the plotted values, so it covers none.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    path: &Path,
) -> Result<(), FileError> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .margin(5)
        .label_font(("sans-serif", 13))
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .draw()
        .map_err(|x| FileError::Plot { path: path.to_owned(), why: x.to_string() })
}

/// The value range `r` extended upwards by a band free of data for a legend of `rows` entries in
/// the upper right of a plotting area `plot_px` pixels tall (the legend then covers no data).
fn legend_room(r: std::ops::Range<f64>, rows: usize, plot_px: f64) -> std::ops::Range<f64> {
    let f = ((LEGEND_ROW_PX * rows as f64 + LEGEND_PAD_PX) / plot_px).min(0.9);
    let span = r.end - r.start;
    r.start..(r.start + span / (1.0 - f))
}

#[cfg(test)]
/// The value at which a legend of `rows` entries begins in a plotting area `plot_px` tall over
/// the range `r` (a value above every datum when `r` came from [`legend_room`]).
fn legend_bottom(r: &std::ops::Range<f64>, rows: usize, plot_px: f64) -> f64 {
    r.end - (r.end - r.start) * (LEGEND_ROW_PX * rows as f64 + LEGEND_PAD_PX) / plot_px
}

/// A legend beside a chart, in its own drawing area: a coloured stroke and the label per entry.
fn legend_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[(String, RGBAColor)],
    path: &Path,
) -> Result<(), FileError> {
    let e = plot_err(path);
    let font = ("sans-serif", 13).into_font();
    for (k, (label, c)) in entries.iter().enumerate() {
        let y = 50 + (k as i32) * 20;
        area.draw(&PathElement::new(vec![(10, y), (34, y)], c.stroke_width(2))).map_err(|x| e(x.to_string()))?;
        area.draw(&Text::new(label.clone(), (40, y - 7), font.clone())).map_err(|x| e(x.to_string()))?;
    }
    Ok(())
}

/// Colour of an exit angle (one per study exit angle, a fallback for others).
fn exit_colour(exit_deg: f64) -> RGBColor {
    match exit_deg.round() as i64 {
        0 => RGBColor(31, 119, 180),
        30 => RGBColor(44, 160, 44),
        45 => RGBColor(255, 127, 14),
        60 => RGBColor(214, 39, 40),
        90 => RGBColor(148, 103, 189),
        _ => RGBColor(90, 90, 90),
    }
}

fn range_of(values: impl Iterator<Item = f64>, pad: f64) -> std::ops::Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let p = ((hi - lo) * pad).max(1e-6);
    (lo - p)..(hi + p)
}

/// Index of the frame nearest `t`.
fn frame_at(a: &PushAnalysis, t: f64) -> usize {
    let dt = if a.times_s.len() > 1 { a.times_s[1] - a.times_s[0] } else { 1.0 };
    (((t - a.times_s[0]) / dt).round().max(0.0) as usize).min(a.times_s.len() - 1)
}

/// Fig. 3: top view of the CoM paths from 1 s before to 2 s after first contact, one panel per
/// speed and entry angle, coloured by exit angle. The wall is the line y = 0; each path is
/// shifted along the wall so its contact lies at x = 0.
pub fn fig3_com_paths(analyses: &[PushAnalysis], path: &Path) -> Result<(), FileError> {
    let mut panels = Vec::new();
    for speed in Speed::ALL {
        for entry in [0.0, 45.0] {
            let mut paths: Vec<TopViewPath> = Vec::new();
            let mut labelled: Vec<f64> = Vec::new();
            for a in
                analyses.iter().filter(|a| a.condition.speed == speed && (a.condition.entry_deg - entry).abs() < 1e-9)
            {
                let t0 = a.contact_s[0];
                let (i0, i1, ic) = (frame_at(a, t0 - 1.0), frame_at(a, t0 + 2.0), frame_at(a, t0));
                let x0 = a.com_m[ic][0];
                let exit = a.condition.exit_deg;
                // One legend entry per exit angle.
                let label = if labelled.contains(&exit) {
                    String::new()
                } else {
                    labelled.push(exit);
                    format!("exit {exit} deg")
                };
                paths.push((label, exit, a.com_m[i0..=i1].iter().map(|p| (p[0] - x0, p[1])).collect()));
            }
            panels.push((format!("{speed}, entry {entry} deg: CoM top view (W)"), paths, Vec::new()));
        }
    }
    top_view_panels(&panels, path)
}

/// Fig. 5: linear momentum over time (along the wall, normal to it, magnitude) of each example
/// push, contact shaded.
pub fn fig5_momentum(examples: &[&PushAnalysis], path: &Path) -> Result<(), FileError> {
    register_font();
    let e = plot_err(path);
    let rows = examples.len().div_ceil(2).max(1);
    let root = SVGBackend::new(path, (1200, 380 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let panels = root.split_evenly((rows, 2));
    for (a, area) in examples.iter().zip(panels.iter()) {
        let p = a.momentum_n_s();
        let t0 = a.contact_s[0];
        let (i0, i1) = (frame_at(a, t0 - 1.0), frame_at(a, t0 + 2.0));
        type Series = (&'static str, RGBColor, Vec<(f64, f64)>);
        let series: [Series; 3] = [
            ("p along wall (x)", RGBColor(31, 119, 180), (i0..=i1).map(|i| (a.times_s[i] - t0, p[i][0])).collect()),
            ("p normal (y)", RGBColor(44, 160, 44), (i0..=i1).map(|i| (a.times_s[i] - t0, p[i][1])).collect()),
            (
                "|p|",
                BLACK,
                (i0..=i1)
                    .map(|i| (a.times_s[i] - t0, (p[i][0].powi(2) + p[i][1].powi(2) + p[i][2].powi(2)).sqrt()))
                    .collect(),
            ),
        ];
        let data = range_of(series.iter().flat_map(|s| s.2.iter().map(|q| q.1)), 0.08);
        let yr = legend_room(data.clone(), 4, 295.0);
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{} ({}): momentum", a.condition, a.recording), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(-1.0..2.0, yr)
            .map_err(|x| e(x.to_string()))?;
        chart.configure_mesh().x_desc("t - t0 (s)").y_desc("momentum (N s)").draw().map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, data.start), (a.contact_s[1] - t0, data.end)],
                RED.mix(0.2).filled(),
            )))
            .map_err(|x| e(x.to_string()))?
            .label("hand on wall")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], RED.mix(0.2).filled()));
        for (name, c, pts) in series {
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(|x| e(x.to_string()))?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        }
        draw_legend(&mut chart, path)?;
    }
    root.present().map_err(|x| e(x.to_string()))
}

/// Fig. 6: for one condition, the force on the wall in B over normalised contact time (data and
/// the Fourier fit per axis) and the top view of the right hand in B (data and the cubic fit).
/// The plot keeps B's axes (x forward, y left); the paper draws x-right, y-front.
pub fn fig6_skill_fit(skill: &ConditionSkill, pushes: &[&PushAnalysis], path: &Path) -> Result<(), FileError> {
    register_font();
    let e = plot_err(path);
    let root = SVGBackend::new(path, (1300, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let (left, right) = root.split_horizontally(700);
    let colours = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44)];
    let fr =
        legend_room(range_of(pushes.iter().flat_map(|p| p.force_samples.iter().flat_map(|s| s.1)), 0.05), 3, 475.0);
    let mut chart = ChartBuilder::on(&left)
        .caption(format!("{}: force on wall in B ({} pushes)", skill.condition, pushes.len()), ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..1.0, fr)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("normalised contact time (0 = first contact, 1 = release)")
        .y_desc("force (N)")
        .draw()
        .map_err(|x| e(x.to_string()))?;
    let fits = [&skill.force_in_com.x, &skill.force_in_com.y, &skill.force_in_com.z];
    for (k, axis) in ["x (forward)", "y (left)", "z (up)"].iter().enumerate() {
        let c = colours[k];
        for p in pushes {
            chart
                .draw_series(LineSeries::new(p.force_samples.iter().map(|s| (s.0, s.1[k])), c.mix(0.15)))
                .map_err(|x| e(x.to_string()))?;
        }
        let f = fits[k];
        chart
            .draw_series(LineSeries::new(
                (0..=200).map(|i| f64::from(i) / 200.0).map(|t| (t, f.eval(t))),
                c.stroke_width(3),
            ))
            .map_err(|x| e(x.to_string()))?
            .label(format!("F{axis} fit"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3)));
    }
    draw_legend(&mut chart, path)?;

    let peak = (0..=100)
        .map(|i| skill.force_in_com.eval(f64::from(i) / 100.0))
        .map(|f| f[0].hypot(f[1]))
        .fold(0.0, f64::max)
        .max(1e-9);
    let inv_k = 0.1 / peak;
    let combined: Vec<[f64; 3]> = (0..=100).map(|i| skill.xi_push(f64::from(i) / 100.0, inv_k)).collect();
    let xr = range_of(
        pushes
            .iter()
            .flat_map(|p| p.hand_samples.iter().map(|s| s.1[0]))
            .chain(combined.iter().map(|c| c[0]))
            .chain([0.0]),
        0.08,
    );
    let xr = legend_room(xr, 3, 475.0);
    let yr = range_of(
        pushes
            .iter()
            .flat_map(|p| p.hand_samples.iter().map(|s| s.1[1]))
            .chain(combined.iter().map(|c| c[1]))
            .chain([0.0]),
        0.08,
    );
    let mut chart = ChartBuilder::on(&right)
        .caption("right hand in B, top view", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(yr, xr)
        .map_err(|x| e(x.to_string()))?;
    chart.configure_mesh().x_desc("y, left (m)").y_desc("x, forward (m)").draw().map_err(|x| e(x.to_string()))?;
    for p in pushes {
        chart
            .draw_series(LineSeries::new(p.hand_samples.iter().map(|s| (s.1[1], s.1[0])), BLUE.mix(0.2)))
            .map_err(|x| e(x.to_string()))?;
    }
    let h = &skill.hand_in_com;
    chart
        .draw_series(LineSeries::new(
            (0..=100).map(|i| f64::from(i) / 100.0).map(|t| (h.y.eval(t), h.x.eval(t))),
            BLACK.stroke_width(3),
        ))
        .map_err(|x| e(x.to_string()))?
        .label("cubic fit")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3)));
    // The combined path xi_push = xi_hand + (1/k) F with 1/k scaled so that the largest offset
    // is 0.1 m (the paper's Fig. 6 right), the offsets as arrows.
    let purple = RGBColor(148, 103, 189);
    chart
        .draw_series(LineSeries::new(combined.iter().map(|x| (x[1], x[0])), purple.stroke_width(3)))
        .map_err(|x| e(x.to_string()))?
        .label(format!("combined, 1/k = {inv_k:.5} m/N"))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], purple.stroke_width(3)));
    for i in 0..=10 {
        let t = f64::from(i) / 10.0;
        let (a, b) = (skill.hand_in_com.eval(t), skill.xi_push(t, inv_k));
        chart
            .draw_series(LineSeries::new([(a[1], a[0]), (b[1], b[0])], purple.mix(0.7).stroke_width(1)))
            .map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(std::iter::once(Circle::new((b[1], b[0]), 2, purple.filled())))
            .map_err(|x| e(x.to_string()))?;
    }
    chart
        .draw_series(std::iter::once(Circle::new((0.0, 0.0), 6, RED.filled())))
        .map_err(|x| e(x.to_string()))?
        .label("CoM")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
    draw_legend(&mut chart, path)?;
    root.present().map_err(|x| e(x.to_string()))
}

/// A range of `v` padded by `pad` of its span, widened so that one metre takes as many pixels
/// along it as along `other` (equal axes), given the pixel sizes of both.
fn equal_ranges(xs: &[f64], ys: &[f64], px: (f64, f64), pad: f64) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (x, y) = (range_of(xs.iter().copied(), pad), range_of(ys.iter().copied(), pad));
    let (sx, sy) = ((x.end - x.start) / px.0, (y.end - y.start) / px.1);
    let s = sx.max(sy);
    let grow = |r: std::ops::Range<f64>, span: f64| {
        let mid = 0.5 * (r.start + r.end);
        (mid - span / 2.0)..(mid + span / 2.0)
    };
    (grow(x, s * px.0), grow(y, s * px.1))
}

/// Fig. 4: the body model of one push at first contact, front view (y, z) and side view (x, z)
/// in the wall frame: each bone a cylinder of its radius (drawn as a band of that width), the
/// bone CoMs and the whole-body CoM.
pub fn fig4_body_model(a: &PushAnalysis, path: &Path) -> Result<(), FileError> {
    register_font();
    let e = plot_err(path);
    let root = SVGBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let (front, side) = root.split_horizontally(500);
    let com = a.com_m.get(frame_at(a, a.contact_s[0])).copied().unwrap_or([0.0; 3]);
    let j = &a.joints_at_contact_m;
    for (area, (h, name)) in [(&front, (1usize, "front view: y (m)")), (&side, (0usize, "side view: x (m)"))] {
        let hs: Vec<f64> = j.iter().map(|p| p[h]).collect();
        let mut zs: Vec<f64> = j.iter().map(|p| p[2]).collect();
        // Room above the head for the legend (2 entries).
        let z = range_of(zs.iter().copied(), 0.15);
        zs.push(legend_room(z, 2, 600.0).end);
        let (hr, zr) = equal_ranges(&hs, &zs, (420.0, 600.0), 0.0);
        let px_per_m = 420.0 / (hr.end - hr.start);
        let mut chart = ChartBuilder::on(area)
            .caption(format!("{}: body model at contact", a.recording), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(hr, zr)
            .map_err(|x| e(x.to_string()))?;
        chart.configure_mesh().x_desc(name).y_desc("z, up (m)").draw().map_err(|x| e(x.to_string()))?;
        for c in &a.cylinders_at_contact {
            let (p, d) = (j[c.bone.proximal.index()], j[c.bone.distal.index()]);
            let width = (2.0 * c.radius_m * px_per_m).round().max(1.0) as u32;
            chart
                .draw_series(LineSeries::new([(p[h], p[2]), (d[h], d[2])], RGBColor(120, 150, 200).stroke_width(width)))
                .map_err(|x| e(x.to_string()))?;
            chart
                .draw_series(std::iter::once(Circle::new((c.com_m[h], c.com_m[2]), 3, BLACK.filled())))
                .map_err(|x| e(x.to_string()))?;
        }
        chart
            .draw_series(std::iter::once(Circle::new((com[h], com[2]), 8, RED.filled())))
            .map_err(|x| e(x.to_string()))?
            .label(format!("CoM ({:.1} kg)", a.mass_kg))
            .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
        chart
            .draw_series(std::iter::once(Circle::new((j[0][h], j[0][2]), 0, BLACK)))
            .map_err(|x| e(x.to_string()))?
            .label("bone CoM")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
        draw_legend(&mut chart, path)?;
    }
    root.present().map_err(|x| e(x.to_string()))
}

/// A point of a sketch, metres.
pub type Xy = (f64, f64);

/// One panel of [`sketches`]: lines, circles (radius in metres), arrows and labelled points on
/// equal axes.
#[derive(Debug, Clone, Default)]
pub struct Sketch {
    /// Title.
    pub title: String,
    /// Axis names (horizontal, vertical).
    pub axes: (String, String),
    /// Polylines: label (empty: none), colour, points.
    pub lines: Vec<(String, RGBColor, Vec<Xy>)>,
    /// Circles: label (empty: none), colour, centre, radius (m).
    pub circles: Vec<(String, RGBColor, (f64, f64), f64)>,
    /// Arrows: label (empty: none), colour, from, to.
    pub arrows: Vec<(String, RGBColor, Xy, Xy)>,
    /// Points: label (empty: none), colour, at.
    pub points: Vec<(String, RGBColor, (f64, f64))>,
}

/// Panels of lines, circles, arrows and points on equal axes, `cols` per row (the paper's Figs.
/// 8 and 9 are drawn with it).
pub fn sketches(panels: &[Sketch], cols: usize, path: &Path) -> Result<(), FileError> {
    register_font();
    let e = plot_err(path);
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (520u32, 480u32);
    let root = SVGBackend::new(path, (w * cols as u32, h * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let areas = root.split_evenly((rows, cols));
    for (p, area) in panels.iter().zip(areas.iter()) {
        let mut xs: Vec<f64> = p.lines.iter().flat_map(|l| l.2.iter().map(|q| q.0)).collect();
        let mut ys: Vec<f64> = p.lines.iter().flat_map(|l| l.2.iter().map(|q| q.1)).collect();
        for (_, _, c, r) in &p.circles {
            xs.extend([c.0 - r, c.0 + r]);
            ys.extend([c.1 - r, c.1 + r]);
        }
        for (_, _, a, b) in &p.arrows {
            xs.extend([a.0, b.0]);
            ys.extend([a.1, b.1]);
        }
        for (_, _, q) in &p.points {
            xs.push(q.0);
            ys.push(q.1);
        }
        let rows = p.lines.iter().filter(|l| !l.0.is_empty()).count()
            + p.circles.iter().filter(|c| !c.0.is_empty()).count()
            + p.arrows.iter().filter(|a| !a.0.is_empty()).count()
            + p.points.iter().filter(|q| !q.0.is_empty()).count();
        let plot_px = (f64::from(w) - 70.0, f64::from(h) - 80.0);
        // Room above the data for the legend, then equal axes around both.
        let padded = range_of(ys.iter().copied(), 0.08);
        ys.push(legend_room(padded.clone(), rows, plot_px.1).end);
        ys.push(padded.start);
        let (xr, yr) = equal_ranges(&xs, &ys, plot_px, 0.0);
        let px_per_m = (f64::from(w) - 70.0) / (xr.end - xr.start);
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(xr, yr)
            .map_err(|x| e(x.to_string()))?;
        chart.configure_mesh().x_desc(&p.axes.0).y_desc(&p.axes.1).draw().map_err(|x| e(x.to_string()))?;
        for (label, c, pts) in &p.lines {
            let c = *c;
            let s = chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(|x| e(x.to_string()))?;
            if !label.is_empty() {
                s.label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            }
        }
        for (label, c, at, r) in &p.circles {
            let c = *c;
            let radius = (r * px_per_m).round().max(2.0) as i32;
            let s = chart
                .draw_series(std::iter::once(Circle::new(*at, radius, c.stroke_width(2))))
                .map_err(|x| e(x.to_string()))?;
            if !label.is_empty() {
                s.label(label.clone()).legend(move |(x, y)| Circle::new((x + 10, y), 5, c.stroke_width(2)));
            }
        }
        for (label, c, a, b) in &p.arrows {
            let c = *c;
            // The shaft, and a head of two strokes a fifth of its length.
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let head = |ang: f64| {
                let (s, co) = ang.sin_cos();
                (b.0 - 0.2 * (dx * co - dy * s), b.1 - 0.2 * (dx * s + dy * co))
            };
            let shape = vec![*a, *b, head(0.4), *b, head(-0.4)];
            let s = chart.draw_series(LineSeries::new(shape, c.stroke_width(2))).map_err(|x| e(x.to_string()))?;
            if !label.is_empty() {
                s.label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            }
        }
        for (label, c, at) in &p.points {
            let c = *c;
            let s =
                chart.draw_series(std::iter::once(Circle::new(*at, 5, c.filled()))).map_err(|x| e(x.to_string()))?;
            if !label.is_empty() {
                s.label(label.clone()).legend(move |(x, y)| Circle::new((x + 10, y), 5, c.filled()));
            }
        }
        if !(p.lines.is_empty() && p.points.is_empty()) {
            draw_legend(&mut chart, path)?;
        }
    }
    root.present().map_err(|x| e(x.to_string()))
}

/// Writes every figure into `dir` and returns the files written.
pub fn write_all(analyses: &[PushAnalysis], skills: &[ConditionSkill], dir: &Path) -> Result<Vec<PathBuf>, FileError> {
    std::fs::create_dir_all(dir).map_err(|x| FileError::io(dir, x))?;
    let mut out = Vec::new();
    let p = dir.join("fig3_com_paths.svg");
    fig3_com_paths(analyses, &p)?;
    out.push(p);
    if let Some(first) = analyses.first() {
        let p = dir.join("fig4_body_model.svg");
        fig4_body_model(first, &p)?;
        out.push(p);
    }
    // Fig. 5 examples as in the paper: shallow and acute cases at both speeds.
    let wanted = ["walking-0-30", "walking-45-90", "jogging-0-45", "jogging-45-60"];
    let mut examples: Vec<&PushAnalysis> =
        wanted.iter().filter_map(|w| analyses.iter().find(|a| a.condition.name() == *w)).collect();
    if examples.is_empty() {
        examples = analyses.iter().take(4).collect();
    }
    let p = dir.join("fig5_momentum.svg");
    fig5_momentum(&examples, &p)?;
    out.push(p);
    for s in skills {
        let pushes: Vec<&PushAnalysis> = analyses.iter().filter(|a| a.condition.same_as(&s.condition, 1e-9)).collect();
        let p = dir.join(format!("fig6_{}.svg", s.condition.name()));
        fig6_skill_fit(s, &pushes, &p)?;
        out.push(p);
    }
    Ok(out)
}

/// One path on a top view: a label (empty: no legend entry), a colour key (exit angle,
/// degrees) and points (x, y).
pub type TopViewPath = (String, f64, Vec<(f64, f64)>);

/// One panel of a top view: title, paths, targets (x, y).
pub type TopViewPanel = (String, Vec<TopViewPath>, Vec<(f64, f64)>);

/// A top view of CoM paths with targets (the paper's Figs. 10 and 11): one panel per speed and
/// entry angle, paths coloured by exit angle, targets as circles, the wall at y = 0.
/// `panels` holds (title, paths, targets).
pub fn top_view_panels(panels: &[TopViewPanel], path: &Path) -> Result<(), FileError> {
    register_font();
    let e = plot_err(path);
    let rows = panels.len().div_ceil(2).max(1);
    let root = SVGBackend::new(path, (1200, 500 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let areas = root.split_evenly((rows, 2));
    for ((title, paths, targets), area) in panels.iter().zip(areas.iter()) {
        let xr = range_of(paths.iter().flat_map(|p| p.2.iter().map(|q| q.0)).chain(targets.iter().map(|t| t.0)), 0.05);
        let rows = 1 + paths.iter().filter(|p| !p.0.is_empty()).count() + usize::from(!targets.is_empty());
        let yr = legend_room(
            range_of(
                paths.iter().flat_map(|p| p.2.iter().map(|q| q.1)).chain(targets.iter().map(|t| t.1)).chain([0.0]),
                0.05,
            ),
            rows,
            410.0,
        );
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(xr.clone(), yr)
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("x along wall (m)")
            .y_desc("y from wall (m)")
            .draw()
            .map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(LineSeries::new([(xr.start, 0.0), (xr.end, 0.0)], BLACK.stroke_width(3)))
            .map_err(|x| e(x.to_string()))?
            .label("wall")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3)));
        for (label, key, pts) in paths {
            let c = exit_colour(*key);
            let series = chart
                .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
                .map_err(|x| e(x.to_string()))?;
            if !label.is_empty() {
                series
                    .label(label.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            }
        }
        if !targets.is_empty() {
            chart
                .draw_series(targets.iter().map(|t| Circle::new(*t, 6, RED.stroke_width(2))))
                .map_err(|x| e(x.to_string()))?
                .label("target")
                .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.stroke_width(2)));
        }
        draw_legend(&mut chart, path)?;
    }
    root.present().map_err(|x| e(x.to_string()))
}

/// Best cost per generation of several campaigns (log scale).
pub fn convergence(title: &str, series: &[(String, Vec<f64>)], path: &Path) -> Result<(), FileError> {
    register_font();
    let e = plot_err(path);
    let root = SVGBackend::new(path, (1240, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    // The legend in a strip of its own beside the chart: 18 campaigns would cover the curves.
    let (plot, strip) = root.split_horizontally(1000);
    let gens = series.iter().map(|s| s.1.len()).max().unwrap_or(1).max(2);
    let lo = series.iter().flat_map(|s| s.1.iter().copied()).filter(|v| *v > 0.0).fold(f64::INFINITY, f64::min);
    let hi = series.iter().flat_map(|s| s.1.iter().copied()).fold(0.0, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo * 0.8, hi * 1.25) } else { (1.0, 10.0) };
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0..gens, (lo..hi).log_scale())
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("CMA-ES generation (count)")
        .y_desc("best c_t so far (dimensionless: 100/m c_p + 0.01/deg c_a + 1/deg c_h)")
        .draw()
        .map_err(|x| e(x.to_string()))?;
    let mut entries = Vec::new();
    for (k, (label, v)) in series.iter().enumerate() {
        let c = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(v.iter().enumerate().map(|(g, c)| (g, c.max(lo))), c.stroke_width(2)))
            .map_err(|x| e(x.to_string()))?;
        entries.push((label.clone(), c));
    }
    legend_strip(&strip, &entries, path)?;
    root.present().map_err(|x| e(x.to_string()))
}

#[cfg(test)]
mod legend_tests {
    use super::*;

    #[test]
    fn the_legend_band_lies_above_every_datum() {
        for (rows, px) in (1..=6).flat_map(|r| [295.0, 410.0, 475.0, 600.0].map(|px| (r, px))).chain([(10, 410.0)]) {
            {
                let r = legend_room(-3.0..5.0, rows, px);
                assert!(legend_bottom(&r, rows, px) >= 5.0 - 1e-9, "{rows} rows, {px} px: {r:?}");
                assert!((r.start + 3.0).abs() < 1e-12, "the bottom stays");
            }
        }
    }
}

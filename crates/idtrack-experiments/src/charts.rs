//! Bar charts (plotters, bitmap; text with a bundled DejaVu font so no system fonts are needed).
//!
//! Plotters draws into an RGB buffer and [`write_png`] encodes it: plotters' own encoder would
//! pull in a second, older `image` and `png` (a slower build for the same file).

use crate::report::Results;
use crate::Method;
use anyhow::Context;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

pub(crate) fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Write an 8-bit RGB image (`pixels.len() == 3 * width * height`, row-major) as a PNG.
///
/// The file appears whole or not at all: it is written beside `path` and renamed into place.
pub fn write_png(path: &Path, width: u32, height: u32, pixels: &[u8]) -> anyhow::Result<()> {
    anyhow::ensure!(
        pixels.len() == 3 * width as usize * height as usize,
        "{}: {} bytes is not a {width}x{height} RGB image",
        path.display(),
        pixels.len()
    );
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("creating a temporary file beside {}", path.display()))?;
    {
        let mut enc = png::Encoder::new(std::io::BufWriter::new(tmp.as_file()), width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc
            .write_header()
            .with_context(|| format!("writing {}", path.display()))?;
        w.write_image_data(pixels)
            .with_context(|| format!("writing {}", path.display()))?;
        w.finish()
            .with_context(|| format!("writing {}", path.display()))?;
    }
    tmp.persist(path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Draw a `width` x `height` picture with `draw` and save it as a PNG at `path`.
pub(crate) fn save_drawing(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    register_font();
    let mut pixels = vec![0u8; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    write_png(path, width, height, &pixels)
}

const GREEN: RGBColor = RGBColor(76, 175, 80);
const RED: RGBColor = RGBColor(229, 57, 53);
const GREY: RGBColor = RGBColor(158, 158, 158);

fn short(m: Method) -> &'static str {
    match m {
        Method::FaceDepth => "FaceNet+D",
        Method::FirstFrameIds => "1st-frame",
        Method::Snnts => "SNNTS",
        Method::Improved => "improved",
    }
}

/// The paper's Fig. 6: share of frames all-correct / incorrect / missed per method, for each
/// experiment, and for the target alone in Exp 3 and Exp 5.
pub fn frame_categories(r: &Results, path: &Path) -> anyhow::Result<()> {
    save_drawing(path, (1600, 800), |root| {
        let areas = root.split_evenly((2, 4));
        // (a) legend
        {
            let a = &areas[0];
            a.draw(&Text::new("(a) legend", (20, 20), ("sans-serif", 22)))?;
            for (i, (label, c)) in [
                ("all people correctly tracked", GREEN),
                ("someone incorrectly tracked", RED),
                ("someone not detected", GREY),
            ]
            .iter()
            .enumerate()
            {
                let y = 80 + 50 * i as i32;
                a.draw(&Rectangle::new([(20, y), (50, y + 25)], c.filled()))?;
                a.draw(&Text::new(*label, (60, y + 4), ("sans-serif", 18)))?;
            }
            a.draw(&Text::new(
                "(g), (h): the target person alone",
                (20, 250),
                ("sans-serif", 16),
            ))?;
        }
        let panels: Vec<(String, &str, bool)> = vec![
            ("(b) Exp 1".into(), "exp1", false),
            ("(c) Exp 2".into(), "exp2", false),
            ("(d) Exp 3".into(), "exp3", false),
            ("(e) Exp 4".into(), "exp4", false),
            ("(f) Exp 5".into(), "exp5", false),
            ("(g) Exp 3, target".into(), "exp3", true),
            ("(h) Exp 5, target".into(), "exp5", true),
        ];
        for (area, (title, exp, target)) in areas[1..].iter().zip(panels) {
            let mut chart = ChartBuilder::on(area)
                .caption(&title, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(0.0..4.0, 0.0..100.0)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .y_desc("% of frames")
                .label_style(("sans-serif", 13))
                .draw()?;
            if !r.runs.contains_key(exp) {
                continue;
            }
            for (i, m) in Method::ALL.iter().enumerate() {
                let keys = if target {
                    [
                        "target_frames_correct",
                        "target_frames_incorrect",
                        "target_frames_missed",
                    ]
                } else {
                    ["frames_all_correct", "frames_incorrect", "frames_missed"]
                };
                let mut base = 0.0;
                let x0 = i as f64 + 0.15;
                let x1 = i as f64 + 0.85;
                for (k, c) in keys.iter().zip([GREEN, RED, GREY]) {
                    let v = r.stat(exp, *m, k).0;
                    if !v.is_finite() {
                        continue;
                    }
                    let top = base + 100.0 * v;
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x0, base), (x1, top)],
                        c.filled(),
                    )))?;
                    base = top;
                }
                chart.draw_series(std::iter::once(Text::new(
                    short(*m),
                    (i as f64 + 0.1, -4.0),
                    ("sans-serif", 13),
                )))?;
            }
        }
        Ok(())
    })
}

/// Table II as bars: MOTA (ours and the paper's) and MOTP per method.
pub fn mota_chart(r: &Results, path: &Path) -> anyhow::Result<()> {
    save_drawing(path, (1000, 450), |root| {
        let (left, right) = root.split_horizontally(500);
        for (area, key, title, scale, ymax) in [
            (
                &left,
                "mota",
                "MOTA (%), mean over experiments",
                100.0,
                100.0,
            ),
            (&right, "motp", "MOTP (m), mean over experiments", 1.0, 0.5),
        ] {
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(45)
                .build_cartesian_2d(0.0..4.0, 0.0..ymax)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .label_style(("sans-serif", 13))
                .draw()?;
            for (i, m) in Method::ALL.iter().enumerate() {
                let (v, sd) = r.stat_over_exps(*m, key);
                let x = i as f64;
                if v.is_finite() {
                    let top = (v * scale).clamp(0.0, ymax);
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x + 0.1, 0.0), (x + 0.5, top)],
                        RGBColor(33, 150, 243).filled(),
                    )))?;
                    chart.draw_series(std::iter::once(PathElement::new(
                        vec![
                            (x + 0.3, (top - sd * scale).max(0.0)),
                            (x + 0.3, (top + sd * scale).min(ymax)),
                        ],
                        BLACK.stroke_width(2),
                    )))?;
                }
                let paper =
                    crate::report::paper::table2(m.key())
                        .map(|(p, a)| if key == "motp" { p } else { a });
                if let Some(p) = paper {
                    chart.draw_series(std::iter::once(Rectangle::new(
                        [(x + 0.5, 0.0), (x + 0.9, p * scale)],
                        RGBColor(255, 152, 0).filled(),
                    )))?;
                }
                chart.draw_series(std::iter::once(Text::new(
                    short(*m),
                    (x + 0.1, -ymax * 0.04),
                    ("sans-serif", 13),
                )))?;
            }
            area.draw(&Rectangle::new(
                [(380, 40), (395, 52)],
                RGBColor(33, 150, 243).filled(),
            ))?;
            area.draw(&Text::new("ours", (400, 40), ("sans-serif", 13)))?;
            area.draw(&Rectangle::new(
                [(380, 60), (395, 72)],
                RGBColor(255, 152, 0).filled(),
            ))?;
            area.draw(&Text::new("paper", (400, 60), ("sans-serif", 13)))?;
        }
        Ok(())
    })
}

/// The soak run's memory and collection sizes over simulated time: resident memory (MiB), the
/// static map's cells, and the entries of every other collection the pipeline holds.
pub fn soak_chart(
    samples: &[crate::diagnose::soak::SoakSample],
    path: &Path,
) -> anyhow::Result<()> {
    anyhow::ensure!(
        !samples.is_empty(),
        "{}: no samples to draw",
        path.display()
    );
    let t_max = samples.last().map_or(1.0, |s| s.t_s / 60.0).max(1e-3);
    let series = |k: &str| -> Vec<(f64, f64)> {
        samples
            .iter()
            .map(|s| (s.t_s / 60.0, s.held.get(k).copied().unwrap_or(0) as f64))
            .collect()
    };
    let top = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(1.0, f64::max) * 1.25;
    const MAP: &str = "tracker.static_map_cells";
    save_drawing(path, (1500, 420), |root| {
        let panels = root.split_evenly((1, 3));
        let rss: Vec<(f64, f64)> = samples.iter().map(|s| (s.t_s / 60.0, s.rss_mib)).collect();
        let map = series(MAP);
        for (area, caption, data) in [
            (&panels[0], "resident memory (MiB)", &rss),
            (&panels[1], "static map cells", &map),
        ] {
            let mut chart = time_panel(area, caption, t_max, top(data))?;
            chart.draw_series(LineSeries::new(
                data.iter().copied(),
                RGBColor(33, 150, 243).stroke_width(2),
            ))?;
        }
        let keys: Vec<String> = samples[0]
            .held
            .keys()
            .filter(|k| k.as_str() != MAP)
            .filter(|k| series(k).iter().any(|p| p.1 > 0.0))
            .cloned()
            .collect();
        let n_max = keys.iter().map(|k| top(&series(k))).fold(1.0, f64::max);
        let mut chart = time_panel(&panels[2], "entries of the other collections", t_max, n_max)?;
        for (i, k) in keys.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            chart
                .draw_series(LineSeries::new(series(k), colour.stroke_width(2)))?
                .label(k.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], colour));
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 11))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

/// A panel with simulated minutes along x, its axes drawn.
fn time_panel<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    caption: &str,
    t_max: f64,
    y_max: f64,
) -> anyhow::Result<
    ChartContext<
        'a,
        BitMapBackend<'b>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_max, 0.0..y_max)?;
    chart
        .configure_mesh()
        .x_desc("simulated minutes")
        .label_style(("sans-serif", 13))
        .draw()?;
    Ok(chart)
}

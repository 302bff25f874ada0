//! The study as a log–log plot of error against wall time (plotters, drawn into memory and
//! encoded as PNG by `image`).

use plotters::prelude::*;

use super::Study;

pub const WIDTH: u32 = 960;
pub const HEIGHT: u32 = 640;

/// Errors below this (an exact method's round-off, or zero) are drawn on it.
const FLOOR: f64 = 1e-16;

pub fn render(study: &Study) -> Result<Vec<u8>, String> {
    crate::font::register();
    let points: Vec<(f64, f64)> = study
        .samples
        .iter()
        .filter(|s| s.error.is_finite() && s.wall > 0.0)
        .map(|s| (s.wall, s.error.max(FLOOR)))
        .collect();
    let span = |v: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = v.fold((f64::INFINITY, 0.0f64), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
        if lo.is_finite() {
            (lo / 2.0, hi * 2.0)
        } else {
            (1e-3, 1.0)
        }
    };
    let (x0, x1) = span(&mut points.iter().map(|p| p.0));
    let (y0, y1) = span(&mut points.iter().map(|p| p.1));

    let mut rgb = vec![0u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&study.title, ("sans-serif", 18))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(76)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("wall time, s")
            .y_desc(study.error_label.as_str())
            .x_label_formatter(&|x| format!("{x:.0e}"))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(e)?;

        let mut methods: Vec<&str> = Vec::new();
        for s in &study.samples {
            if !methods.contains(&s.method.as_str()) {
                methods.push(&s.method);
            }
        }
        for (i, method) in methods.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let mut curve: Vec<(f64, f64)> = study
                .samples
                .iter()
                .filter(|s| s.method == *method && s.error.is_finite() && s.wall > 0.0)
                .map(|s| (s.wall, s.error.max(FLOOR)))
                .collect();
            if curve.is_empty() {
                continue;
            }
            curve.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(curve.clone(), colour.stroke_width(2)))
                .map_err(e)?
                .label(*method)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(curve.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                .map_err(e)?;
        }
        let front: Vec<(f64, f64)> = study
            .samples
            .iter()
            .filter(|s| s.pareto && s.wall > 0.0)
            .map(|s| (s.wall, s.error.max(FLOOR)))
            .collect();
        chart
            .draw_series(
                front
                    .iter()
                    .map(|&p| Circle::new(p, 9, BLACK.stroke_width(2))),
            )
            .map_err(e)?
            .label("Pareto front")
            .legend(|(x, y)| Circle::new((x + 10, y), 6, BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    encode(WIDTH, HEIGHT, rgb)
}

pub(super) fn encode(width: u32, height: u32, rgb: Vec<u8>) -> Result<Vec<u8>, String> {
    let img = image::RgbImage::from_raw(width, height, rgb).ok_or("plot buffer size")?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(png)
}

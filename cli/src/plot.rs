//! Line charts and histograms as PNG (plotters, labelled with Debian's DejaVu Sans).

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;

const FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

fn font() -> Result<()> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let bytes = std::fs::read(FONT)
            .map_err(|e| format!("{FONT}: {e} (Debian package fonts-dejavu-core)"))?;
        plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            Box::leak(bytes.into_boxed_slice()),
        )
        .map_err(|_| format!("{FONT} is not a usable font"))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// A named series of (x, y) points.
pub type Series = (String, Vec<(f64, f64)>);

/// Lines with markers; `y_max` fixes the axis (0 → from the data).
pub fn lines(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
) -> Result<()> {
    font()?;
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let xs = series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0));
    let ys: Vec<f64> = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.1))
        .filter(|y| y.is_finite())
        .collect();
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let y1 = ys.iter().copied().fold(0.0f64, f64::max) * 1.1 + 1e-9;
    let y0 = if log_y {
        ys.iter()
            .copied()
            .filter(|&y| y > 0.0)
            .fold(f64::INFINITY, f64::min)
            * 0.8
    } else {
        0.0
    };
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60);
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .x_label_formatter(&tick)
                .y_label_formatter(&tick)
                .label_style(("sans-serif", 14))
                .draw()?;
            for (i, (name, points)) in series.iter().enumerate() {
                let colour = PALETTE[i % PALETTE.len()];
                chart
                    .draw_series(LineSeries::new(
                        points.iter().copied().filter(|p| p.1.is_finite()),
                        colour.stroke_width(2),
                    ))?
                    .label(name.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                if points.len() <= 40 {
                    chart.draw_series(
                        points
                            .iter()
                            .filter(|p| p.1.is_finite())
                            .map(|&p| Circle::new(p, 3, colour.filled())),
                    )?;
                }
            }
            chart
                .configure_series_labels()
                .position(legend_position(series, (x0, x1), (y0, y1), log_y))
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()?;
        }};
    }
    if log_y {
        draw!(builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?);
    } else {
        draw!(builder.build_cartesian_2d(x0..x1, y0..y1)?);
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// An axis label: a whole number without a decimal point ("16", not "16.0"), any other with the
/// fewest decimals, up to 4, that write it ("0.3" for 0.1 + 0.2).
fn tick(v: &f64) -> String {
    (0..=4usize)
        .map(|decimals| format!("{v:.decimals$}"))
        .find(|s| {
            s.parse::<f64>()
                .is_ok_and(|p| (p - v).abs() <= 1e-9 * v.abs())
        })
        .unwrap_or_else(|| format!("{v:.4}"))
}

/// The corner or side of the plot where the legend covers the fewest points of the lines
/// (sampled along each segment, in axis fractions).
fn legend_position(
    series: &[Series],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    log_y: bool,
) -> SeriesLabelPosition {
    let fy = |y: f64| {
        if log_y {
            (y.max(y0).ln() - y0.ln()) / (y1.ln() - y0.ln())
        } else {
            (y - y0) / (y1 - y0)
        }
    };
    let fx = |x: f64| (x - x0) / (x1 - x0).max(1e-12);
    let mut samples = Vec::new();
    for (_, points) in series {
        let points: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.1.is_finite())
            .map(|&(x, y)| (fx(x), fy(y)))
            .collect();
        samples.extend(points.windows(2).flat_map(|w| {
            (0..10).map(move |k| {
                (
                    w[0].0 + (w[1].0 - w[0].0) * f64::from(k) / 10.0,
                    w[0].1 + (w[1].1 - w[0].1) * f64::from(k) / 10.0,
                )
            })
        }));
        samples.extend(points.last());
    }
    // the legend's box, roughly: the longest label's width, a row per series
    let longest = series
        .iter()
        .map(|(n, _)| n.chars().count())
        .max()
        .unwrap_or(0) as f64;
    let (w, h) = (
        (longest * 8.0 + 50.0) / 700.0,
        (series.len() as f64 * 20.0 + 14.0) / 420.0,
    );
    use SeriesLabelPosition::*;
    // corners first: of equally clear places the first wins
    let boxes = [
        (UpperLeft, 0.0, 1.0 - h),
        (UpperRight, 1.0 - w, 1.0 - h),
        (LowerRight, 1.0 - w, 0.0),
        (LowerLeft, 0.0, 0.0),
        (MiddleRight, 1.0 - w, 0.5 - h / 2.0),
        (MiddleLeft, 0.0, 0.5 - h / 2.0),
    ];
    let covered = |&(_, bx, by): &(SeriesLabelPosition, f64, f64)| {
        samples
            .iter()
            .filter(|&&(x, y)| x >= bx && x <= bx + w && y >= by && y <= by + h)
            .count()
    };
    boxes
        .iter()
        .min_by_key(|b| covered(b))
        .map_or(UpperRight, |b| b.0.clone())
}

/// Histograms of several value sets with shared bins of `bin` width from 0 to `max`, as
/// fractions, drawn as step lines so they can overlap.
pub fn histogram(
    path: &Path,
    title: &str,
    x_label: &str,
    bin: f64,
    max: f64,
    sets: &[(String, Vec<f64>)],
) -> Result<()> {
    let bins = (max / bin).ceil() as usize;
    let series: Vec<Series> = sets
        .iter()
        .map(|(name, values)| {
            let mut counts = vec![0usize; bins];
            for &v in values {
                counts[((v / bin) as usize).min(bins - 1)] += 1;
            }
            let n = values.len().max(1) as f64;
            let mut pts = Vec::with_capacity(2 * bins);
            for (k, &c) in counts.iter().enumerate() {
                let f = c as f64 / n;
                pts.push((k as f64 * bin, f));
                pts.push(((k + 1) as f64 * bin, f));
            }
            (name.clone(), pts)
        })
        .collect();
    lines(path, title, x_label, "fraction", &series, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(points: &[(f64, f64)]) -> Vec<Series> {
        vec![("a series".to_string(), points.to_vec())]
    }

    #[test]
    fn axis_labels_write_whole_numbers_without_a_decimal_point() {
        let labels: Vec<String> = [16.0, 10000.0, 0.0, 2.5, 0.01, 0.1 + 0.2, 1.0e-5]
            .iter()
            .map(tick)
            .collect();
        assert_eq!(labels, ["16", "10000", "0", "2.5", "0.01", "0.3", "0.0000"]);
    }

    #[test]
    fn the_legend_goes_where_the_lines_are_not() {
        use SeriesLabelPosition::*;
        let placed = |points: &[(f64, f64)], log_y: bool| {
            legend_position(&line(points), (0.0, 1.0), (0.01, 1.1), log_y)
        };
        // a line rising from the lower left to the upper right leaves the other two corners
        assert!(matches!(
            placed(&[(0.0, 0.01), (1.0, 1.1)], false),
            UpperLeft | LowerRight
        ));
        // along the top: a lower position
        assert!(matches!(
            placed(&[(0.0, 1.05), (1.0, 1.05)], false),
            LowerLeft | LowerRight
        ));
        // falling steeply then flat near the bottom, on a log axis: an upper corner but the left
        assert!(matches!(
            placed(&[(0.0, 1.0), (0.05, 0.02), (1.0, 0.015)], true),
            UpperRight | MiddleRight
        ));
    }
}

//! The latency distribution plot of `dimrad bench latency --plot`: the
//! cumulative distribution of every measured latency on a logarithmic
//! time axis — end to end and the two pipeline hops at the real rate with
//! the raw hops paced alongside, end to end at the fastest flat-out step
//! without loss, and the five 1 kHz reference hops.

use std::path::Path;

use plotters::prelude::*;

use crate::report::{BenchReport, Curve};
use dimrad::system::register_embedded_font;

/// Writes the PNG.
pub fn plot_latency(path: &Path, report: &BenchReport) -> anyhow::Result<()> {
    register_embedded_font()?;
    // The real rate in full; of the flat-out ramp only the end to end of
    // its fastest step without loss (more curves would be unreadable).
    let mut curves: Vec<&Curve> = report
        .modes
        .iter()
        .filter(|mode| mode.speed <= 1.0)
        .flat_map(|mode| mode.curves())
        .collect();
    if let Some(fastest) = report
        .modes
        .iter()
        .rev()
        .find(|mode| mode.speed > 1.0 && mode.frames_lost == 0)
    {
        curves.extend(fastest.curves().first());
    }
    curves.extend(report.reference.streams().map(|(_, hop)| hop.curve()));
    let points = || curves.iter().flat_map(|curve| curve.cdf_us.iter());
    let low_us = points().map(|p| p.0).fold(f64::INFINITY, f64::min).max(0.1);
    let high_us = points().map(|p| p.0).fold(1.0, f64::max);
    let (low_us, high_us) = if low_us < high_us {
        (low_us * 0.8, high_us * 1.25)
    } else {
        (0.1, 1e6)
    };
    let root = BitMapBackend::new(path, (1100, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let title = format!(
        "DimRad latency, {} frames per mode, {} CPUs{}",
        report.frames,
        report.cpus,
        if report.stress {
            ", all cores loaded"
        } else {
            ""
        }
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((low_us..high_us).log_scale(), 0f64..1f64)?;
    chart
        .configure_mesh()
        .x_desc("Latency [µs]")
        .y_desc("Cumulative fraction")
        .label_style(("sans-serif", 14))
        .draw()?;
    for (index, curve) in curves.iter().enumerate() {
        let color = Palette99::pick(index).to_rgba();
        chart
            .draw_series(std::iter::once(PathElement::new(
                curve.cdf_us.clone(),
                color.stroke_width(2),
            )))?
            .label(curve.label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()?;
    root.present()?;
    Ok(())
}

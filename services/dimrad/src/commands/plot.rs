//! The error histograms of `dimrad eval --plot`, drawn like the paper's
//! figure: the PDF of estimate − truth before and after the network, for
//! depth and for height, in 0.5 cm bins over ±10 cm.

use std::path::Path;

use dimrad_pipeline::evaluation::{
    bin_stats, BinStats, DimensionErrors, RecordingEvaluation, RISE_BINS_CM,
};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

/// Label font, embedded so that plotting needs no system fonts
/// (DejaVu Sans, licence in `assets/DejaVuSans-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const BIN_CM: f32 = 0.5;
/// Picks one coordinate of an error pair.
type Coordinate = fn(&DimensionErrors) -> f32;
const RANGE_CM: f32 = 10.0;
const BEFORE: RGBColor = RGBColor(0, 114, 189);
const AFTER: RGBColor = RGBColor(115, 201, 133);

/// Makes the embedded font plotters' "sans-serif" (every plot of the CLI
/// draws its labels with it).
pub fn register_embedded_font() -> anyhow::Result<()> {
    register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| anyhow::anyhow!("the embedded font is invalid"))
}

/// Writes the two-panel PNG.
pub fn plot_error_histograms(
    path: &Path,
    initial: &[DimensionErrors],
    enhanced: &[DimensionErrors],
) -> anyhow::Result<()> {
    register_embedded_font()?;
    let root = BitMapBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let dimensions: [(&str, Coordinate); 2] =
        [("depth", |e| e.depth_cm), ("height", |e| e.height_cm)];
    for (panel, (name, coordinate)) in panels.iter().zip(dimensions) {
        let before = density(initial.iter().map(coordinate));
        let after = density(enhanced.iter().map(coordinate));
        let top = before.iter().chain(&after).copied().fold(0.05f32, f32::max) * 1.1;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("Error distribution in stairs {name} estimation"),
                ("sans-serif", 22),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-RANGE_CM..RANGE_CM, 0f32..top)?;
        chart
            .configure_mesh()
            .x_desc("Error [cm]")
            .y_desc("PDF")
            .label_style(("sans-serif", 14))
            .draw()?;
        for (bins, color, label) in [
            (&before, BEFORE, "Error before enhancement"),
            (&after, AFTER, "Error after NN enhancement"),
        ] {
            chart
                .draw_series(bins.iter().enumerate().map(|(index, &height)| {
                    let left = -RANGE_CM + index as f32 * BIN_CM;
                    Rectangle::new(
                        [(left, 0.0), (left + BIN_CM, height)],
                        color.mix(0.6).filled(),
                    )
                }))?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.mix(0.6).filled())
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// Probability density per bin over ±10 cm (errors outside are counted in
/// the total but drawn nowhere, as in the paper's figure).
fn density(errors: impl Iterator<Item = f32>) -> Vec<f32> {
    let bins = (2.0 * RANGE_CM / BIN_CM) as usize;
    let mut counts = vec![0f32; bins];
    let mut total = 0f32;
    for error in errors {
        total += 1.0;
        let bin = ((error + RANGE_CM) / BIN_CM).floor();
        if (0.0..bins as f32).contains(&bin) {
            counts[bin as usize] += 1.0;
        }
    }
    if total > 0.0 {
        counts.iter_mut().for_each(|count| *count /= total * BIN_CM);
    }
    counts
}

/// Writes the two-panel PNG of the height bias against the true rise (per
/// recording: the last fused estimate; per 2 cm bin: the staircase fits'
/// and the initial estimates' mean error) and of the tracked distance's
/// error against the true distance to the first riser (every frame).
pub fn plot_rise_bias_and_distance(
    path: &Path,
    evaluations: &[RecordingEvaluation],
) -> anyhow::Result<()> {
    register_embedded_font()?;
    let root = BitMapBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let bins = bin_stats(evaluations, &RISE_BINS_CM, |t| t.height_cm);
    let mut bias = ChartBuilder::on(&panels[0])
        .caption("Height error against the true rise", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(10f32..24f32, -RANGE_CM..RANGE_CM)?;
    bias.configure_mesh()
        .x_desc("True rise [cm]")
        .y_desc("Error [cm]")
        .label_style(("sans-serif", 14))
        .draw()?;
    bias.draw_series(evaluations.iter().filter_map(|e| {
        e.fused
            .map(|f| Circle::new((e.truth.height_cm, f.height_cm), 3, AFTER.filled()))
    }))?
    .label("fused (last of each approach)")
    .legend(|(x, y)| Circle::new((x + 7, y), 3, AFTER.filled()));
    let bin_line = |pick: fn(&BinStats) -> Option<f64>| -> Vec<(f32, f32)> {
        bins.iter()
            .filter_map(|b| pick(b).map(|v| (0.5 * (b.min_cm + b.max_cm), v as f32)))
            .collect()
    };
    for (points, color, label) in [
        (
            bin_line(|b| b.staircase.height.bias_cm),
            BLACK,
            "staircase fit, bin mean",
        ),
        (
            bin_line(|b| b.initial.height.bias_cm),
            BEFORE,
            "initial, bin mean",
        ),
    ] {
        bias.draw_series(std::iter::once(PathElement::new(
            points,
            color.stroke_width(2),
        )))?
        .label(label)
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 15, y)], color.stroke_width(2)));
    }
    bias.configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;

    let mut distance = ChartBuilder::on(&panels[1])
        .caption(
            "Distance error against the distance to the first riser",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0f32..5f32, -30f32..30f32)?;
    distance
        .configure_mesh()
        .x_desc("True distance [m]")
        .y_desc("Tracked distance error [cm]")
        .label_style(("sans-serif", 14))
        .draw()?;
    distance.draw_series(
        evaluations
            .iter()
            .flat_map(|e| &e.frames)
            .filter_map(|f| f.first_riser_m.zip(f.distance))
            .map(|(truth_m, (error_m, _))| {
                Circle::new((truth_m, error_m * 100.0), 2, BEFORE.mix(0.5).filled())
            }),
    )?;
    root.present()?;
    Ok(())
}

//! Input helpers shared by the subcommands.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context;
use dimrad_core::radar_config::RadarConfig;
use dimrad_dimensioning::network::EnhancementNetwork;
use dimrad_pipeline::PipelineConfig;
use dimrad_runtime::runtime::Shutdown;
use dimrad_settings::LoadedSettings;

/// Writes the parser's warnings to `err`, naming the file and lines; warnings
/// with the same message (commands the host passes through without
/// interpreting them, say) share one line.
pub fn warn_about_config(
    path: &Path,
    config: &RadarConfig,
    err: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    let mut messages: Vec<&str> = Vec::new();
    for warning in config.warnings() {
        if !messages.contains(&warning.message.as_str()) {
            messages.push(&warning.message);
        }
    }
    for message in messages {
        let commands: Vec<String> = config
            .warnings()
            .iter()
            .filter(|warning| warning.message == message)
            .map(|warning| format!("{} (line {})", warning.command, warning.line))
            .collect();
        writeln!(
            err,
            "warning: {}: {}: {message}",
            path.display(),
            commands.join(", ")
        )?;
    }
    Ok(())
}

/// The per-frame chain's settings from `path` (a dimrad.toml; none:
/// config/dimrad.toml if it exists, else the built-in defaults), the
/// whole document checked.
pub fn load_settings(path: Option<&Path>) -> anyhow::Result<PipelineConfig> {
    Ok(LoadedSettings::load(path)?.settings.pipeline())
}

/// The enhancement network of a model file.
pub fn load_model(path: &Path) -> anyhow::Result<EnhancementNetwork> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read model {}", path.display()))?;
    Ok(EnhancementNetwork::from_json(
        &text,
        &path.display().to_string(),
    )?)
}

/// Progress of a long loop on stderr: a line at every tenth of the work and
/// at its end, readable in a terminal and in a log alike.
pub fn report_progress(
    err: &mut dyn std::io::Write,
    what: &str,
    done: usize,
    total: usize,
) -> std::io::Result<()> {
    let step = (total / 10).max(1);
    if done == total || done.is_multiple_of(step) {
        writeln!(err, "{what}: {done}/{total}")?;
    }
    Ok(())
}

/// Waits up to `timeout` until `published` says a running system publishes
/// what a consumer command reads (polling every 50 ms); false if it never
/// did, or shutdown was requested.
pub(super) fn wait_for_publisher(
    shutdown: &Shutdown,
    timeout: Duration,
    mut published: impl FnMut() -> anyhow::Result<bool>,
) -> anyhow::Result<bool> {
    let deadline = Instant::now() + timeout;
    loop {
        if published()? {
            return Ok(true);
        }
        if Instant::now() >= deadline || !shutdown.sleep(Duration::from_millis(50)) {
            return Ok(false);
        }
    }
}

/// A `--wait-s` value: finite seconds from 0 to one day.
pub(super) fn wait_seconds(text: &str) -> Result<f64, String> {
    let seconds: f64 = text
        .parse()
        .map_err(|_| format!("{text:?} is not a number of seconds"))?;
    if (0.0..=86_400.0).contains(&seconds) {
        Ok(seconds)
    } else {
        Err(format!("{text}: expected seconds from 0 to 86400"))
    }
}

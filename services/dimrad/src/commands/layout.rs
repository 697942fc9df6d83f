//! `dimrad layout`: the memory layout of the stair event as one JSON
//! object, for consumers written in other languages.

use std::io::Write;

use dimrad_client::layout::stair_event_layout;

/// Arguments of `dimrad layout` (none).
#[derive(Debug, clap::Args)]
pub struct LayoutArgs {}

/// Runs `dimrad layout`.
pub fn run(_args: &LayoutArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let layout = stair_event_layout();
    let fields: Vec<_> = layout
        .fields
        .iter()
        .map(|field| {
            serde_json::json!({
                "name": field.name, "offset": field.offset,
                "size": field.size, "type": field.kind,
            })
        })
        .collect();
    let json = serde_json::json!({
        "type_name": layout.type_name,
        "layout_version": layout.layout_version,
        "size": layout.size,
        "alignment": layout.alignment,
        "fields": fields,
    });
    writeln!(out, "{json}")?;
    Ok(())
}

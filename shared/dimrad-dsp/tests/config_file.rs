//! The shipped `config/dimrad.toml` lists every `[dsp]` key at its default.

use dimrad_dsp::DspConfig;
use serde::Deserialize;

#[derive(Debug, Deserialize)]
struct File {
    dsp: DspConfig,
}

const SHIPPED: &str = include_str!("../../../config/dimrad.toml");

#[test]
fn the_shipped_dsp_section_equals_the_defaults() {
    let file: File = toml::from_str(SHIPPED).unwrap();
    assert_eq!(file.dsp, DspConfig::default());
}

#[test]
fn the_shipped_section_lists_every_key() {
    // Equal to the defaults proves nothing for a key left out, so count
    // them: one `key = value` line per field of DspConfig and CfarConfig.
    let empty: File = toml::from_str("[dsp]\n").unwrap();
    assert_eq!(empty.dsp, DspConfig::default());
    let mut in_dsp = false;
    let mut keys = 0;
    for line in SHIPPED.lines() {
        if line.starts_with('[') {
            in_dsp = line == "[dsp]" || line.starts_with("[dsp.");
        } else if in_dsp && !line.starts_with('#') && line.contains(" = ") {
            keys += 1;
        }
    }
    assert_eq!(keys, 10 + 5, "10 [dsp] keys and 5 [dsp.range_cfar] keys");
}

#[test]
fn unknown_and_misspelt_keys_are_rejected() {
    let error = toml::from_str::<File>("[dsp]\nangle_fft_sise = 32\n").unwrap_err();
    assert!(error.to_string().contains("angle_fft_sise"), "{error}");
    let error = toml::from_str::<File>("[dsp.range_cfar]\nkind = \"greatest_of\"\n").unwrap_err();
    assert!(error.to_string().contains("greatest_of"), "{error}");
}

//! The WT901 serial protocol: output cycles (acceleration, rate, angle and
//! other packet types) with random values, mutated, or noise, pushed in
//! random chunks into one long-lived decoder that is sometimes reset (a
//! reconnect). After each input: bytes in = skipped + 11 · packets +
//! buffered, and an undamaged input is decoded in full.

use dimrad_core::wt901::{
    encode_wt901_packet, Wt901Decoder, Wt901Mount, Wt901PacketKind, WT901_PACKET_BYTES,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::counters::{Counters, FuzzTarget};
use crate::mutate::{chunks, mutate_bytes, noise};

pub(crate) struct Wt901Target {
    decoder: Wt901Decoder,
    stream: Vec<u8>,
}

impl Wt901Target {
    pub(crate) fn new() -> Self {
        Self {
            decoder: Wt901Decoder::new(Wt901Mount::XForwardZUp),
            stream: Vec::new(),
        }
    }
}

/// Cycles of accel + rate (+ angle, + an unknown type); returns the
/// readings they hold.
fn valid_stream(rng: &mut ChaCha8Rng, out: &mut Vec<u8>) -> u64 {
    let cycles = rng.random_range(1..20);
    for _ in 0..cycles {
        let values =
            |rng: &mut ChaCha8Rng| [rng.random(), rng.random(), rng.random(), rng.random()];
        out.extend(encode_wt901_packet(Wt901PacketKind::Accel, values(rng)));
        out.extend(encode_wt901_packet(Wt901PacketKind::Gyro, values(rng)));
        if rng.random() {
            out.extend(encode_wt901_packet(Wt901PacketKind::Angle, values(rng)));
        }
        if rng.random_range(0..4) == 0 {
            let mut other = encode_wt901_packet(Wt901PacketKind::Angle, values(rng));
            other[1] = 0x54;
            other[10] = other[..10].iter().fold(0u8, |s, &b| s.wrapping_add(b));
            out.extend(other);
        }
    }
    cycles
}

impl FuzzTarget for Wt901Target {
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64 {
        self.stream.clear();
        let mut intact_readings = None;
        if rng.random_range(0..4) == 0 {
            noise(rng, 500, &mut self.stream);
        } else {
            let readings = valid_stream(rng, &mut self.stream);
            if mutate_bytes(rng, &mut self.stream, &[0x55], 6) == 0 {
                intact_readings = Some(readings);
            }
        }
        // A reconnect drops what is buffered (and counts it as skipped).
        if intact_readings.is_some() || rng.random_range(0..8) == 0 {
            self.decoder.reset();
        }
        let before = self.decoder.stats();
        let mut readings = 0u64;
        let decoder = &mut self.decoder;
        for chunk in chunks(rng, &self.stream, 40) {
            decoder.push(chunk, |reading| {
                readings += 1;
                assert!(reading.accel_mps2.iter().all(|a| a.is_finite()));
                assert!(reading.gyro_radps.iter().all(|g| g.is_finite()));
            });
        }
        let after = decoder.stats();
        assert_eq!(
            after.bytes_in - before.bytes_in,
            self.stream.len() as u64,
            "input {input}"
        );
        assert_eq!(
            after.bytes_in,
            after.skipped_bytes
                + WT901_PACKET_BYTES as u64 * after.packets
                + decoder.buffered_bytes() as u64,
            "input {input}: bytes in != skipped + packets + buffered ({after:?})"
        );
        assert_eq!(after.readings - before.readings, readings, "input {input}");
        if let Some(expected) = intact_readings {
            assert_eq!(
                readings, expected,
                "input {input}: an intact stream lost readings"
            );
            assert_eq!(
                after.checksum_errors, before.checksum_errors,
                "input {input}"
            );
        }
        counters.add("readings", readings);
        counters.add("packets", after.packets - before.packets);
        counters.add(
            "checksum_errors",
            after.checksum_errors - before.checksum_errors,
        );
        counters.add("skipped_bytes", after.skipped_bytes - before.skipped_bytes);
        self.stream.len() as u64
    }
}

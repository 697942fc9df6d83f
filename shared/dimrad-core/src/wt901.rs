//! The WitMotion WT901 binary IMU protocol (as the WT901/JY901 family sends
//! it over UART, default 9600 or 115200 baud): a streaming, resynchronising,
//! allocation-free decoder into readings in the DimRad sensor frame, and an
//! encoder (for the device emulator and the tests).
//!
//! Every packet is 11 bytes: `0x55`, a type byte, four little-endian `i16`
//! and a checksum, the low byte of the sum of the first 10 bytes. Types:
//! `0x51` acceleration (x, y, z, temperature), scale ±16 g over ±32768;
//! `0x52` angular rate (x, y, z, temperature), ±2000 °/s; `0x53` angle
//! (roll, pitch, yaw, version), ±180°. Other types (time, magnetometer,
//! quaternion...) are valid packets that DimRad skips.
//!
//! Axes: DimRad's sensor frame is x forward along the radar boresight, y
//! left, z up (conventions §1). The WT901 prints its axes on the module; the
//! default [`Wt901Mount::XForwardZUp`] has the module's X along the
//! boresight and its Z out of the top face, so its axes are ours unchanged:
//! at rest and level a_z = +1 g (specific force, as conventions §3.4 wants),
//! and its right-handed rates are ours (a nose-up pitch reads negative g_y).
//! [`Wt901Mount::XForwardZDown`] is the module upside down (rotated 180°
//! about X): y and z change sign, for rates and angles alike.

//!
//! ```
//! use dimrad_core::wt901::{encode_wt901_packet, Wt901Decoder, Wt901Mount, Wt901PacketKind, Wt901Reading};
//!
//! let mut stream = vec![0x00, 0x13]; // garbage before the first packet
//! stream.extend(encode_wt901_packet(Wt901PacketKind::Accel, [0, 0, 2048, 0])); // +1 g on z
//! stream.extend(encode_wt901_packet(Wt901PacketKind::Gyro, [0, -164, 0, 0])); // ≈ −10 °/s about y
//! let mut decoder = Wt901Decoder::new(Wt901Mount::default());
//! let mut readings = Vec::new();
//! decoder.push(&stream, |reading: &Wt901Reading| readings.push(*reading));
//! assert_eq!(readings.len(), 1);
//! assert!((readings[0].accel_mps2[2] - 9.80665).abs() < 1e-4);
//! assert!(readings[0].gyro_radps[1] < 0.0); // a nose-up pitch rate
//! assert_eq!(decoder.stats().skipped_bytes, 2);
//! ```

const G_MPS2: f32 = 9.806_65;

/// First byte of every packet.
pub const WT901_START_BYTE: u8 = 0x55;
/// Bytes of every packet, start byte and checksum included.
pub const WT901_PACKET_BYTES: usize = 11;
/// Acceleration full scale: ±16 g at ±32768.
pub const WT901_ACCEL_FULL_SCALE_G: f32 = 16.0;
/// Angular-rate full scale: ±2000 °/s at ±32768.
pub const WT901_GYRO_FULL_SCALE_DPS: f32 = 2000.0;
/// Angle full scale: ±180° at ±32768.
pub const WT901_ANGLE_FULL_SCALE_DEG: f32 = 180.0;

/// The packet types DimRad reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wt901PacketKind {
    /// 0x51: acceleration.
    Accel,
    /// 0x52: angular rate.
    Gyro,
    /// 0x53: angle.
    Angle,
}

impl Wt901PacketKind {
    /// The type byte.
    pub const fn code(self) -> u8 {
        match self {
            Self::Accel => 0x51,
            Self::Gyro => 0x52,
            Self::Angle => 0x53,
        }
    }
}

/// How the module is mounted on the plate (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wt901Mount {
    /// Module X forward, Z up: its axes are the sensor frame's.
    #[default]
    XForwardZUp,
    /// Module X forward, Z down (upside down): y and z flip sign.
    XForwardZDown,
}

impl Wt901Mount {
    fn apply(self, v: [f32; 3]) -> [f32; 3] {
        match self {
            Self::XForwardZUp => v,
            Self::XForwardZDown => [v[0], -v[1], -v[2]],
        }
    }
}

/// One IMU reading in the DimRad sensor frame and SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wt901Reading {
    /// Specific force, m/s².
    pub accel_mps2: [f32; 3],
    /// Angular rate, rad/s, right-handed about the sensor axes.
    pub gyro_radps: [f32; 3],
    /// The module's own roll, pitch, yaw in rad about x, y, z of the sensor
    /// frame; NaN until the first angle packet. It may be one output cycle
    /// older than the rates (the module sends the angle after them).
    pub angle_rad: [f32; 3],
}

/// Counters of a [`Wt901Decoder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Wt901Stats {
    /// Bytes pushed.
    pub bytes_in: u64,
    /// Bytes skipped while searching for a packet start.
    pub skipped_bytes: u64,
    /// Packets with a wrong checksum (dropped; the search resumes after
    /// their start byte).
    pub checksum_errors: u64,
    /// Valid packets of every type.
    pub packets: u64,
    /// Readings handed out.
    pub readings: u64,
}

/// Streaming WT901 decoder: push bytes in chunks of any size; a reading is
/// handed out as soon as an acceleration and an angular-rate packet have
/// both arrived since the previous one. Allocation-free.
#[derive(Debug, Clone)]
pub struct Wt901Decoder {
    mount: Wt901Mount,
    packet: [u8; WT901_PACKET_BYTES],
    filled: usize,
    reading: Wt901Reading,
    fresh_accel: bool,
    fresh_gyro: bool,
    stats: Wt901Stats,
}

impl Wt901Decoder {
    /// A decoder for a module mounted as `mount`.
    pub fn new(mount: Wt901Mount) -> Self {
        Self {
            mount,
            packet: [0; WT901_PACKET_BYTES],
            filled: 0,
            reading: Wt901Reading {
                angle_rad: [f32::NAN; 3],
                ..Wt901Reading::default()
            },
            fresh_accel: false,
            fresh_gyro: false,
            stats: Wt901Stats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> Wt901Stats {
        self.stats
    }

    /// Bytes of a packet not yet complete, held for the next push.
    pub fn buffered_bytes(&self) -> usize {
        self.filled
    }

    /// Forgets a partial packet (its bytes are counted as skipped, so that
    /// `bytes_in = skipped_bytes + 11 · packets + buffered_bytes` always
    /// holds) and the half-assembled reading (after a reconnect); the
    /// counters are kept.
    pub fn reset(&mut self) {
        self.stats.skipped_bytes += self.filled as u64;
        self.filled = 0;
        self.fresh_accel = false;
        self.fresh_gyro = false;
    }

    /// Feeds bytes; calls `on_reading` for every reading they complete.
    pub fn push(&mut self, bytes: &[u8], mut on_reading: impl FnMut(&Wt901Reading)) {
        self.stats.bytes_in += bytes.len() as u64;
        for &byte in bytes {
            if self.filled == 0 && byte != WT901_START_BYTE {
                self.stats.skipped_bytes += 1;
                continue;
            }
            self.packet[self.filled] = byte;
            self.filled += 1;
            if self.filled == WT901_PACKET_BYTES {
                self.finish_packet(&mut on_reading);
            }
        }
    }

    fn finish_packet(&mut self, on_reading: &mut impl FnMut(&Wt901Reading)) {
        let sum = self.packet[..10]
            .iter()
            .fold(0u8, |sum, &byte| sum.wrapping_add(byte));
        if sum != self.packet[10] {
            self.stats.checksum_errors += 1;
            // Resynchronise: the start byte was false; search again from the
            // byte after it, through the bytes already held.
            self.stats.skipped_bytes += 1;
            let held = self.packet;
            self.filled = 0;
            for &byte in &held[1..] {
                if self.filled == 0 && byte != WT901_START_BYTE {
                    self.stats.skipped_bytes += 1;
                    continue;
                }
                self.packet[self.filled] = byte;
                self.filled += 1;
            }
            return;
        }
        self.filled = 0;
        self.stats.packets += 1;
        let value = |i: usize| {
            f32::from(i16::from_le_bytes([
                self.packet[2 + 2 * i],
                self.packet[3 + 2 * i],
            ]))
        };
        let scaled = |full_scale: f32| [0, 1, 2].map(|i| value(i) * full_scale / 32768.0);
        match self.packet[1] {
            0x51 => {
                let g = scaled(WT901_ACCEL_FULL_SCALE_G);
                self.reading.accel_mps2 = self.mount.apply(g.map(|a| a * G_MPS2));
                self.fresh_accel = true;
            }
            0x52 => {
                let dps = scaled(WT901_GYRO_FULL_SCALE_DPS);
                self.reading.gyro_radps = self.mount.apply(dps.map(f32::to_radians));
                self.fresh_gyro = true;
            }
            0x53 => {
                let deg = scaled(WT901_ANGLE_FULL_SCALE_DEG);
                self.reading.angle_rad = self.mount.apply(deg.map(f32::to_radians));
            }
            _ => {}
        }
        if self.fresh_accel && self.fresh_gyro {
            self.fresh_accel = false;
            self.fresh_gyro = false;
            self.stats.readings += 1;
            on_reading(&self.reading);
        }
    }
}

/// One WT901 packet of `kind` carrying the four raw words `values`.
pub fn encode_wt901_packet(kind: Wt901PacketKind, values: [i16; 4]) -> [u8; WT901_PACKET_BYTES] {
    let mut packet = [0; WT901_PACKET_BYTES];
    packet[0] = WT901_START_BYTE;
    packet[1] = kind.code();
    for (i, value) in values.iter().enumerate() {
        packet[2 + 2 * i..4 + 2 * i].copy_from_slice(&value.to_le_bytes());
    }
    packet[10] = packet[..10]
        .iter()
        .fold(0u8, |sum, &byte| sum.wrapping_add(byte));
    packet
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(stream: &[u8], mount: Wt901Mount) -> (Vec<Wt901Reading>, Wt901Stats) {
        let mut decoder = Wt901Decoder::new(mount);
        let mut readings = Vec::new();
        // Byte by byte, to cross every packet boundary.
        for byte in stream {
            decoder.push(std::slice::from_ref(byte), |r| readings.push(*r));
        }
        (readings, decoder.stats())
    }

    #[test]
    fn scale_factors_follow_the_datasheet() {
        let mut stream = Vec::new();
        stream.extend(encode_wt901_packet(
            Wt901PacketKind::Angle,
            [16384, -8192, 0, 0],
        ));
        stream.extend(encode_wt901_packet(
            Wt901PacketKind::Accel,
            [-2048, 0, 2048, 0],
        ));
        stream.extend(encode_wt901_packet(
            Wt901PacketKind::Gyro,
            [0, 16384, -32768, 0],
        ));
        let (readings, stats) = decode(&stream, Wt901Mount::XForwardZUp);
        assert_eq!(readings.len(), 1);
        let r = readings[0];
        assert!((r.accel_mps2[0] + G_MPS2).abs() < 1e-4 && (r.accel_mps2[2] - G_MPS2).abs() < 1e-4);
        assert!((r.gyro_radps[1] - 1000f32.to_radians()).abs() < 1e-5);
        assert!((r.gyro_radps[2] + 2000f32.to_radians()).abs() < 1e-5);
        assert!((r.angle_rad[0] - 90f32.to_radians()).abs() < 1e-6);
        assert!((r.angle_rad[1] + 45f32.to_radians()).abs() < 1e-6);
        assert_eq!(
            (stats.packets, stats.skipped_bytes, stats.checksum_errors),
            (3, 0, 0)
        );
    }

    #[test]
    fn an_upside_down_module_flips_y_and_z() {
        let mut stream = Vec::new();
        stream.extend(encode_wt901_packet(
            Wt901PacketKind::Accel,
            [2048, 2048, -2048, 0],
        ));
        stream.extend(encode_wt901_packet(
            Wt901PacketKind::Gyro,
            [164, 164, 164, 0],
        ));
        let (readings, _) = decode(&stream, Wt901Mount::XForwardZDown);
        let r = readings[0];
        assert!(r.accel_mps2[0] > 0.0 && r.accel_mps2[1] < 0.0 && r.accel_mps2[2] > 0.0);
        assert!(r.gyro_radps[0] > 0.0 && r.gyro_radps[1] < 0.0 && r.gyro_radps[2] < 0.0);
        assert!(r.angle_rad[0].is_nan());
    }

    #[test]
    fn a_bad_checksum_is_counted_and_the_next_packet_still_found() {
        let accel = encode_wt901_packet(Wt901PacketKind::Accel, [1, 2, 3, 4]);
        let gyro = encode_wt901_packet(Wt901PacketKind::Gyro, [5, 6, 7, 8]);
        let mut corrupt = accel;
        corrupt[4] ^= 0xff;
        // A corrupt packet, then a false start byte in garbage, then a good pair.
        let mut stream = corrupt.to_vec();
        stream.extend([0x55, 0x51, 0x00]);
        stream.extend(accel);
        stream.extend(gyro);
        let (readings, stats) = decode(&stream, Wt901Mount::default());
        assert_eq!(readings.len(), 1);
        assert_eq!(stats.packets, 2);
        assert!(stats.checksum_errors >= 2, "{stats:?}");
        assert!(stats.skipped_bytes >= 11 + 3, "{stats:?}");
    }

    #[test]
    fn a_reset_counts_the_partial_packet_it_drops_as_skipped() {
        let accel = encode_wt901_packet(Wt901PacketKind::Accel, [1, 2, 3, 4]);
        let gyro = encode_wt901_packet(Wt901PacketKind::Gyro, [5, 6, 7, 8]);
        let mut decoder = Wt901Decoder::new(Wt901Mount::XForwardZUp);
        decoder.push(&accel[..6], |_| {});
        assert_eq!(decoder.buffered_bytes(), 6);
        decoder.reset();
        assert_eq!(decoder.buffered_bytes(), 0);
        let mut readings = 0;
        decoder.push(&accel, |_| {});
        decoder.push(&gyro, |_| readings += 1);
        let stats = decoder.stats();
        assert_eq!(readings, 1);
        assert_eq!(
            (stats.bytes_in, stats.skipped_bytes, stats.packets),
            (28, 6, 2)
        );
        assert_eq!(
            stats.bytes_in,
            stats.skipped_bytes + 11 * stats.packets + decoder.buffered_bytes() as u64
        );
    }
}

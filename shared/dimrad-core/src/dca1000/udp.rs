//! DCA1000 raw-mode UDP data packets (data port 4098).
//!
//! Each datagram is a 10-byte header — a little-endian `u32` sequence number
//! counting from 1, then a little-endian 48-bit count of the stream bytes sent
//! before this packet — followed by the payload, the next bytes of the
//! `adc_data.bin` stream. Reassembly into frames is [`super::FrameAssembler`].

use thiserror::Error;

/// Bytes of the raw-mode header: 4 of sequence number, 6 of byte count.
pub const PACKET_HEADER_BYTES: usize = 10;
/// Largest byte count the 48-bit header field can carry.
pub const MAX_BYTE_COUNT: u64 = (1 << 48) - 1;

const SEQUENCE_BYTES: usize = 4;

/// One parsed raw-mode packet, borrowing its payload from the datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawPacket<'a> {
    /// Sequence number, from 1; a gap means a lost packet.
    pub sequence: u32,
    /// Stream bytes sent before this packet, i.e. the stream offset of the
    /// payload's first byte (at most [`MAX_BYTE_COUNT`]).
    pub byte_count: u64,
    /// The stream bytes this packet carries.
    pub payload: &'a [u8],
}

/// Why [`parse_packet`] rejected a datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum PacketError {
    /// The datagram cannot hold a header and at least one payload byte.
    #[error(
        "datagram is {bytes} bytes, expected at least {} \
         (a {}-byte header and a payload)",
        PACKET_HEADER_BYTES + 1,
        PACKET_HEADER_BYTES
    )]
    TooShort {
        /// Length of the rejected datagram.
        bytes: usize,
    },
    /// The sequence number is 0; the DCA1000 numbers packets from 1.
    #[error("sequence number is 0, expected 1 or more (the DCA1000 numbers packets from 1)")]
    ZeroSequence,
}

/// Parses one datagram received on the data port.
pub fn parse_packet(datagram: &[u8]) -> Result<RawPacket<'_>, PacketError> {
    if datagram.len() <= PACKET_HEADER_BYTES {
        return Err(PacketError::TooShort {
            bytes: datagram.len(),
        });
    }
    let (header, payload) = datagram.split_at(PACKET_HEADER_BYTES);
    let mut sequence = [0; SEQUENCE_BYTES];
    sequence.copy_from_slice(&header[..SEQUENCE_BYTES]);
    let sequence = u32::from_le_bytes(sequence);
    if sequence == 0 {
        return Err(PacketError::ZeroSequence);
    }
    let mut byte_count = [0; 8];
    byte_count[..PACKET_HEADER_BYTES - SEQUENCE_BYTES].copy_from_slice(&header[SEQUENCE_BYTES..]);
    Ok(RawPacket {
        sequence,
        byte_count: u64::from_le_bytes(byte_count),
        payload,
    })
}

/// Writes the raw-mode header for a packet numbered `sequence` whose payload
/// starts at stream offset `byte_count`.
///
/// # Panics
/// If `byte_count` exceeds [`MAX_BYTE_COUNT`] (it does not fit 48 bits).
pub fn write_packet_header(sequence: u32, byte_count: u64, header: &mut [u8; PACKET_HEADER_BYTES]) {
    assert!(
        byte_count <= MAX_BYTE_COUNT,
        "byte count {byte_count} does not fit the 48-bit header field"
    );
    header[..SEQUENCE_BYTES].copy_from_slice(&sequence.to_le_bytes());
    header[SEQUENCE_BYTES..]
        .copy_from_slice(&byte_count.to_le_bytes()[..PACKET_HEADER_BYTES - SEQUENCE_BYTES]);
}

impl RawPacket<'_> {
    /// This packet's header bytes.
    ///
    /// # Panics
    /// As [`write_packet_header`].
    pub fn header(&self) -> [u8; PACKET_HEADER_BYTES] {
        let mut header = [0; PACKET_HEADER_BYTES];
        write_packet_header(self.sequence, self.byte_count, &mut header);
        header
    }

    /// Length of the datagram that carries this packet.
    pub fn datagram_bytes(&self) -> usize {
        PACKET_HEADER_BYTES + self.payload.len()
    }

    /// Writes header and payload into the start of `out` and returns that
    /// datagram, ready for `UdpSocket::send`.
    ///
    /// # Panics
    /// If `out` is shorter than [`RawPacket::datagram_bytes`], or as
    /// [`write_packet_header`].
    pub fn write_datagram<'b>(&self, out: &'b mut [u8]) -> &'b [u8] {
        let datagram = &mut out[..self.datagram_bytes()];
        let (header, payload) = datagram.split_at_mut(PACKET_HEADER_BYTES);
        header.copy_from_slice(&self.header());
        payload.copy_from_slice(self.payload);
        datagram
    }
}

/// Cuts `stream` into raw-mode packets of `payload_bytes` (the last may be
/// shorter), numbered from `first_sequence` with byte counts from
/// `first_byte_count` — what the DCA1000 sends, for tests and the simulator.
///
/// # Panics
/// If `payload_bytes` is 0.
pub fn packetize(
    stream: &[u8],
    payload_bytes: usize,
    first_sequence: u32,
    first_byte_count: u64,
) -> Packetize<'_> {
    assert!(payload_bytes > 0, "packets need at least one payload byte");
    Packetize {
        chunks: stream.chunks(payload_bytes),
        sequence: first_sequence,
        byte_count: first_byte_count,
    }
}

/// Iterator of [`packetize`]: the packets of a stream, in order.
#[derive(Debug, Clone)]
pub struct Packetize<'a> {
    chunks: std::slice::Chunks<'a, u8>,
    sequence: u32,
    byte_count: u64,
}

impl<'a> Iterator for Packetize<'a> {
    type Item = RawPacket<'a>;

    fn next(&mut self) -> Option<RawPacket<'a>> {
        let payload = self.chunks.next()?;
        let packet = RawPacket {
            sequence: self.sequence,
            byte_count: self.byte_count,
            payload,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.byte_count += payload.len() as u64;
        Some(packet)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.chunks.size_hint()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_fields_are_little_endian() {
        let mut header = [0; PACKET_HEADER_BYTES];
        write_packet_header(0x0403_0201, 0x0000_0a09_0807_0605, &mut header);
        assert_eq!(header, [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]);
        let datagram = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 0xaa, 0xbb];
        let packet = parse_packet(&datagram).unwrap();
        assert_eq!(packet.sequence, 0x0403_0201);
        assert_eq!(packet.byte_count, 0x0a09_0807_0605);
        assert_eq!(packet.payload, &[0xaa, 0xbb]);
    }

    #[test]
    fn short_and_zero_numbered_datagrams_are_errors() {
        for bytes in 0..=PACKET_HEADER_BYTES {
            assert_eq!(
                parse_packet(&[1; 16][..bytes]),
                Err(PacketError::TooShort { bytes })
            );
        }
        assert_eq!(
            PacketError::TooShort { bytes: 7 }.to_string(),
            "datagram is 7 bytes, expected at least 11 (a 10-byte header and a payload)"
        );
        assert_eq!(parse_packet(&[0; 11]), Err(PacketError::ZeroSequence));
    }

    #[test]
    fn packetize_numbers_and_offsets_consecutive_packets() {
        let stream: Vec<u8> = (0..25).collect();
        let packets: Vec<_> = packetize(&stream, 10, 7, 100).collect();
        assert_eq!(packets.len(), 3);
        assert_eq!(
            (
                packets[2].sequence,
                packets[2].byte_count,
                packets[2].payload
            ),
            (9, 120, &stream[20..])
        );
        let mut out = [0; 32];
        let datagram = packets[1].write_datagram(&mut out);
        assert_eq!(parse_packet(datagram), Ok(packets[1]));
    }
}

//! Raw ADC frames as the DCA1000 EVM records them (`adc_data.bin`) and
//! streams them (raw-mode UDP), for the xWR16xx 2-lane complex 16-bit format.
//!
//! - [`RawFrameLayout`]: the validated dimensions of a frame; [`RawCube`]:
//!   one frame of samples in preallocated `[chirp][rx][sample]` storage;
//!   [`RawCubeView`]: one frame in borrowed storage (e.g. shared memory),
//!   what the DSP chain reads.
//! - [`decode_frame`] / [`encode_frame`]: one frame of bytes to and from a cube.
//! - [`AdcFileReader`] / [`AdcFileWriter`]: `adc_data.bin` frame by frame over
//!   any [`std::io::Read`] / [`std::io::Write`].
//! - [`parse_packet`], [`FrameAssembler`]: the UDP stream reassembled into
//!   frames, with lost, duplicated and late packets accounted for;
//!   [`packetize`] produces such a stream.
//!
//! Everything is sized at creation; the per-frame and per-packet calls
//! allocate nothing. Nothing here opens a file or a socket.
//!
//! ```
//! use dimrad_core::dca1000::{
//!     packetize, AdcFileReader, AdcFileWriter, FrameAssembler, RawCube, RawFrameLayout,
//!     DEFAULT_FRAME_SLOTS,
//! };
//! use num_complex::Complex;
//!
//! // 8 samples, 4 RX, 2 TX (TDM), 2 loops: 4 chirps, 8 virtual antennas.
//! let layout = RawFrameLayout::new(8, 4, 2, 2)?;
//! let mut cube = RawCube::new(layout);
//! // Loop 1, virtual antenna k = 4·tx + rx = 5 is chirp 3, RX1.
//! cube.virtual_channel_mut(1, 5)[0] = Complex::new(100, -100);
//!
//! // Record two frames, then read them back one at a time.
//! let mut writer = AdcFileWriter::new(Vec::new(), layout);
//! writer.write_frame(&cube)?;
//! writer.write_frame(&cube)?;
//! let recording = writer.into_inner();
//! assert_eq!(recording.len(), 2 * layout.frame_bytes());
//!
//! let mut reader = AdcFileReader::new(&recording[..], layout, 0.1);
//! let mut read_back = RawCube::new(layout);
//! while let Some(frame) = reader.next_frame(&mut read_back)? {
//!     assert_eq!(read_back, cube);
//!     assert_eq!(frame.t_s, frame.index as f64 * 0.1);
//! }
//! assert_eq!(reader.trailing_partial_bytes(), 0);
//!
//! // The same recording as the DCA1000 streams it over UDP.
//! let mut assembler = FrameAssembler::new(layout, DEFAULT_FRAME_SLOTS)?;
//! let mut complete_frames = 0;
//! for packet in packetize(&recording, 1456, 1, 0) {
//!     assembler.push(&packet, |frame| {
//!         assert!(frame.is_complete());
//!         frame.decode_into(&mut read_back).unwrap();
//!         complete_frames += 1;
//!     });
//! }
//! assert_eq!(complete_frames, 2);
//! assert_eq!(read_back.sample(3, 1, 0), Complex::new(100, -100));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod assembler;
mod codec;
mod cube;
mod file;
mod layout;
mod udp;

pub use assembler::{
    AssembledFrame, AssemblerCreateError, AssemblerStats, FrameAssembler, PacketDisposition,
    DEFAULT_FRAME_SLOTS, MAX_FRAMES_AHEAD, MAX_FRAME_SLOTS, RESYNC_PACKETS,
};
pub use codec::{
    decode_frame, decode_samples_into, encode_frame, DecodeFrameError, DecodeSamplesError,
    EncodeFrameError,
};
pub use cube::{CubeLengthError, RawCube, RawCubeView};
pub use file::{AdcFileReader, AdcFileWriter, AdcReadError, AdcWriteError, FrameInfo};
pub use layout::{
    LayoutError, RawFrameLayout, BYTES_PER_COMPLEX_SAMPLE, MAX_LOOPS, MAX_RX_CHANNELS,
    MAX_SAMPLES_PER_CHIRP, MAX_TX_CHANNELS,
};
pub use udp::{
    packetize, parse_packet, write_packet_header, PacketError, Packetize, RawPacket,
    MAX_BYTE_COUNT, PACKET_HEADER_BYTES,
};

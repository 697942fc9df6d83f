//! Mutations shared by the targets: byte-level damage and random chunking.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Applies up to `max_mutations` random mutations to `data`: a byte
/// replaced, inserted or deleted, a 32-bit word overwritten (a corrupt
/// length or counter), `token` (a magic word or start byte) spliced in, a
/// slice repeated, or the data cut short. Returns how many were applied.
pub fn mutate_bytes(
    rng: &mut ChaCha8Rng,
    data: &mut Vec<u8>,
    token: &[u8],
    max_mutations: usize,
) -> usize {
    let count = rng.random_range(0..=max_mutations);
    for _ in 0..count {
        if data.is_empty() {
            data.push(rng.random());
            continue;
        }
        let at = rng.random_range(0..data.len());
        match rng.random_range(0..8) {
            0 | 1 => data[at] = rng.random(),
            2 => data.insert(at, rng.random()),
            3 => {
                data.remove(at);
            }
            4 => {
                let end = (at + 4).min(data.len());
                let word: u32 = match rng.random_range(0..3) {
                    0 => rng.random(),
                    1 => rng.random_range(0..64),
                    _ => u32::MAX - rng.random_range(0..64),
                };
                data[at..end].copy_from_slice(&word.to_le_bytes()[..end - at]);
            }
            5 => {
                data.splice(at..at, token.iter().copied());
            }
            6 => {
                let end = rng.random_range(at..=data.len().min(at + 64));
                let repeated: Vec<u8> = data[at..end].to_vec();
                data.splice(end..end, repeated);
            }
            _ => data.truncate(at),
        }
    }
    count
}

/// Splits `data` into random chunks of 1 to `max_chunk` bytes, as reads
/// from a serial port or a pipe deliver them.
pub fn chunks<'a>(
    rng: &'a mut ChaCha8Rng,
    data: &'a [u8],
    max_chunk: usize,
) -> impl Iterator<Item = &'a [u8]> + 'a {
    let mut rest = data;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let (chunk, later) = rest.split_at(rng.random_range(1..=rest.len().min(max_chunk)));
        rest = later;
        Some(chunk)
    })
}

/// Random bytes, up to `max_len` of them.
pub fn noise(rng: &mut ChaCha8Rng, max_len: usize, out: &mut Vec<u8>) {
    let len = rng.random_range(0..=max_len);
    out.extend((0..len).map(|_| rng.random::<u8>()));
}

/// An unstructured input for a text parser, in 2 of 10 cases: noise (up to
/// 400 bytes), or `seed` with up to 6 byte-level mutations around `token`;
/// `None` in the other 8, where the target mutates the seed's structure.
/// `bytes` is the reused buffer.
pub fn unstructured_text(
    rng: &mut ChaCha8Rng,
    seed: &str,
    token: &[u8],
    bytes: &mut Vec<u8>,
) -> Option<String> {
    bytes.clear();
    match rng.random_range(0..10) {
        0 => noise(rng, 400, bytes),
        1 => {
            bytes.extend_from_slice(seed.as_bytes());
            mutate_bytes(rng, bytes, token, 6);
        }
        _ => return None,
    }
    Some(String::from_utf8_lossy(bytes).into_owned())
}

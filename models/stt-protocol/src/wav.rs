//! WAV headers read once for every side: the speech process (files it is
//! asked to transcribe), the engine (which checks a file before it sends it,
//! so a bad one is refused with its name instead of costing the child) and
//! the voices (espeak-ng's and Piper's output). A header that would make a
//! reader divide by zero, allocate without bound or misread its samples is
//! refused here with what is wrong and the allowed range.

use std::fmt;

/// The slowest rate accepted: below it no speech is left to hear, and 0 Hz
/// divides by zero in a resampler.
pub const MIN_RATE: u32 = 1_000;
/// The fastest rate accepted (studio recorders reach 384 kHz).
pub const MAX_RATE: u32 = 384_000;
/// Channels accepted (a microphone array has a few; 0 has no samples).
pub const MAX_CHANNELS: u16 = 32;
/// The longest file accepted, in seconds: a session's turn is seconds, a
/// recorded lesson an hour or two; longer would be read into memory whole.
pub const MAX_SECONDS: u64 = 4 * 3600;
/// The most sample bytes accepted, whatever the duration: a file is read
/// into memory whole (as f32, up to four times this), and 4 h at 384 kHz on
/// 32 channels would be terabytes. 2 GiB holds about 3 h of 48 kHz 16-bit
/// stereo; 4 h of 16 kHz 16-bit mono is 0.46 GB.
pub const MAX_DATA_BYTES: usize = 2 << 30;

/// What a WAV file's header says about its samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub rate: u32,
    pub channels: u16,
    pub bits: u16,
    /// IEEE float samples (format 3), else integer PCM (format 1).
    pub float: bool,
    /// Where the samples start in the file.
    pub data_offset: usize,
    /// Bytes of samples: the `data` chunk's declared size, or everything
    /// after its tag when the size is larger than the file (espeak-ng writes
    /// 0xFFFFFFFF, "unknown", when it writes to a pipe).
    pub data_len: usize,
}

impl Header {
    pub fn bytes_per_frame(&self) -> usize {
        self.channels as usize * (self.bits as usize / 8)
    }

    /// Samples per channel.
    pub fn frames(&self) -> usize {
        self.data_len / self.bytes_per_frame()
    }

    pub fn seconds(&self) -> f64 {
        self.frames() as f64 / self.rate as f64
    }
}

/// Why a header was refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WavError(pub String);

impl fmt::Display for WavError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WavError {}

/// The rate and channel count within the limits.
pub fn check_spec(rate: u32, channels: u16) -> Result<(), WavError> {
    if !(MIN_RATE..=MAX_RATE).contains(&rate) {
        return Err(WavError(format!(
            "a sample rate of {rate} Hz; allowed: {MIN_RATE}..={MAX_RATE} Hz"
        )));
    }
    if channels == 0 || channels > MAX_CHANNELS {
        return Err(WavError(format!(
            "{channels} channels; allowed: 1..={MAX_CHANNELS}"
        )));
    }
    Ok(())
}

fn le16(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

fn le32(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// Read the header from the start of a file: `bytes` needs to hold the
/// chunks up to the `data` tag (the samples themselves may be cut off).
/// `file_len` is the whole file's size, for the duration check.
pub fn parse_header(bytes: &[u8], file_len: u64) -> Result<Header, WavError> {
    let bad = |m: String| Err(WavError(m));
    if bytes.len() < 12 || &bytes[..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return bad("not a WAV file (no RIFF/WAVE header)".into());
    }
    let mut fmt: Option<(u16, u16, u32, u16)> = None;
    let mut i = 12usize;
    while i.checked_add(8).is_some_and(|end| end <= bytes.len()) {
        let id = &bytes[i..i + 4];
        let len = le32(bytes, i + 4) as usize;
        let body = i + 8;
        if id == b"fmt " {
            if len < 16 || body + 16 > bytes.len() {
                return bad(format!(
                    "the fmt chunk is {len} bytes; at least 16 are needed"
                ));
            }
            let mut format = le16(bytes, body);
            // WAVE_FORMAT_EXTENSIBLE: the real format is the sub-format GUID's
            // first two bytes.
            if format == 0xFFFE && len >= 40 && body + 26 <= bytes.len() {
                format = le16(bytes, body + 24);
            }
            fmt = Some((
                format,
                le16(bytes, body + 2),
                le32(bytes, body + 4),
                le16(bytes, body + 14),
            ));
        } else if id == b"data" {
            let Some((format, channels, rate, bits)) = fmt else {
                return bad("the data chunk comes before any fmt chunk".into());
            };
            let float = match (format, bits) {
                (1, 8 | 16 | 24 | 32) => false,
                (3, 32) => true,
                (1 | 3, _) => {
                    return bad(format!(
                        "{bits}-bit samples in format {format}; allowed: integer PCM of 8, 16, 24 or 32 bits, or 32-bit float"
                    ))
                }
                _ => {
                    return bad(format!(
                        "sample format {format}; allowed: 1 (integer PCM) or 3 (float)"
                    ))
                }
            };
            check_spec(rate, channels)?;
            let in_file = usize::try_from(file_len)
                .unwrap_or(usize::MAX)
                .saturating_sub(body);
            // 0xFFFFFFFF (a writer to a pipe) or past the end: what is there.
            let data_len = if len > in_file { in_file } else { len };
            let h = Header {
                rate,
                channels,
                bits,
                float,
                data_offset: body,
                data_len,
            };
            let limit = MAX_SECONDS * rate as u64;
            if h.frames() as u64 > limit {
                return bad(format!(
                    "{:.0} s of audio; allowed: at most {MAX_SECONDS} s",
                    h.seconds()
                ));
            }
            if h.data_len > MAX_DATA_BYTES {
                return bad(format!(
                    "{} MiB of samples; allowed: at most {} MiB",
                    h.data_len >> 20,
                    MAX_DATA_BYTES >> 20
                ));
            }
            return Ok(h);
        }
        // Chunks are padded to an even size.
        match body.checked_add(len).and_then(|e| e.checked_add(len & 1)) {
            Some(next) => i = next,
            None => break,
        }
    }
    let within = if bytes.len() as u64 >= HEADER_BYTES {
        format!(" in the first {} KiB", HEADER_BYTES / 1024)
    } else {
        String::new()
    };
    if fmt.is_none() {
        bad(format!("no fmt chunk{within}"))
    } else {
        bad(format!("no data chunk{within}"))
    }
}

/// How much of a file's start is read for its header: other chunks (LIST,
/// bext) may come before the samples.
pub const HEADER_BYTES: u64 = 1 << 20;

/// Read and check the header of the WAV file at `path` (a regular file:
/// a FIFO or device would block or never end).
pub fn read_header(path: &std::path::Path) -> Result<Header, WavError> {
    use std::io::Read;
    let io = |e: std::io::Error| WavError(e.to_string());
    // Checked on the opened file (no window to swap in a FIFO); the open
    // itself does not block on one. O_NONBLOCK, spelt out: this crate has
    // no libc (0o4000 on Linux's common architectures).
    #[cfg(target_os = "linux")]
    const O_NONBLOCK: i32 = 0o4000;
    #[cfg(not(target_os = "linux"))]
    const O_NONBLOCK: i32 = 0;
    use std::os::unix::fs::OpenOptionsExt;
    let f = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(O_NONBLOCK)
        .open(path)
        .map_err(io)?;
    let meta = f.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(WavError("not a regular file".into()));
    }
    let mut start = Vec::new();
    f.take(HEADER_BYTES).read_to_end(&mut start).map_err(io)?;
    parse_header(&start, meta.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wav(format: u16, channels: u16, rate: u32, bits: u16, data: &[u8]) -> Vec<u8> {
        let mut b = b"RIFF\0\0\0\0WAVEfmt ".to_vec();
        b.extend_from_slice(&16u32.to_le_bytes());
        b.extend_from_slice(&format.to_le_bytes());
        b.extend_from_slice(&channels.to_le_bytes());
        b.extend_from_slice(&rate.to_le_bytes());
        b.extend_from_slice(&(rate * 2).to_le_bytes());
        b.extend_from_slice(&2u16.to_le_bytes());
        b.extend_from_slice(&bits.to_le_bytes());
        b.extend_from_slice(b"LIST\x03\0\0\0abc\0");
        b.extend_from_slice(b"data");
        b.extend_from_slice(&(data.len() as u32).to_le_bytes());
        b.extend_from_slice(data);
        b
    }

    #[test]
    fn a_plain_file_reads_past_other_chunks() {
        let b = wav(1, 1, 16_000, 16, &[0; 3200]);
        let h = parse_header(&b, b.len() as u64).unwrap();
        assert_eq!(
            (h.rate, h.channels, h.bits, h.float),
            (16_000, 1, 16, false)
        );
        assert_eq!(h.frames(), 1600);
        assert_eq!(&b[h.data_offset - 8..h.data_offset - 4], b"data");
    }

    #[test]
    fn zero_hertz_and_zero_channels_are_refused_with_the_range() {
        let b = wav(1, 1, 0, 16, &[0; 4]);
        let e = parse_header(&b, b.len() as u64).unwrap_err().0;
        assert!(e.contains("0 Hz") && e.contains("1000..=384000"), "{e}");
        let b = wav(1, 0, 16_000, 16, &[0; 4]);
        let e = parse_header(&b, b.len() as u64).unwrap_err().0;
        assert!(e.contains("0 channels") && e.contains("1..=32"), "{e}");
    }

    #[test]
    fn odd_sample_sizes_and_formats_are_refused() {
        for (format, bits) in [(1, 0), (1, 12), (1, 64), (3, 64), (2, 16), (0, 16)] {
            let b = wav(format, 1, 16_000, bits, &[0; 8]);
            assert!(parse_header(&b, b.len() as u64).is_err(), "{format}/{bits}");
        }
        let b = wav(3, 2, 48_000, 32, &[0; 8]);
        assert!(parse_header(&b, b.len() as u64).unwrap().float);
    }

    #[test]
    fn a_size_past_the_end_is_what_the_file_holds_and_length_is_capped() {
        let mut b = wav(1, 1, 16_000, 16, &[0; 100]);
        let n = b.len();
        b[n - 104..n - 100].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(parse_header(&b, n as u64).unwrap().data_len, 100);
        // A header claiming a file of 1 TB at 1 kHz, 8-bit mono: too long.
        let mut b = wav(1, 1, 1_000, 8, &[]);
        let n = b.len();
        b[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = parse_header(&b, 1 << 40).unwrap_err().0;
        assert!(e.contains("at most 14400 s"), "{e}");
        // A minute at 384 kHz on 32 channels of 32 bits: short, but 3 GiB.
        let mut b = wav(1, 32, 384_000, 32, &[]);
        let n = b.len();
        b[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = parse_header(&b, 3 << 30).unwrap_err().0;
        assert!(e.contains("at most 2048 MiB"), "{e}");
        // A declared size of 0 is an empty file, not "the rest".
        let mut b = wav(1, 1, 16_000, 16, &[]);
        b.extend_from_slice(b"LIST\x02\0\0\0ab");
        assert_eq!(parse_header(&b, b.len() as u64).unwrap().data_len, 0);
    }

    #[test]
    fn truncated_and_garbage_headers_are_errors_not_panics() {
        let b = wav(1, 1, 16_000, 16, &[0; 10]);
        for n in 0..b.len() {
            let _ = parse_header(&b[..n], n as u64);
        }
        let mut b = b"RIFF\0\0\0\0WAVE".to_vec();
        b.extend_from_slice(b"junk\xff\xff\xff\xff");
        assert_eq!(
            parse_header(&b, b.len() as u64).unwrap_err().0,
            "no fmt chunk"
        );
    }
}

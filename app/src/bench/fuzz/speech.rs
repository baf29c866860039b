//! The speech side's readers: the line protocol between the engine and the
//! ear, and WAV headers (the files the ear transcribes and the voices
//! write).

use super::targets::bucket;
use super::Outcome;
use serde::{de::DeserializeOwned, Serialize};

use tutor_stt_protocol as proto;

use proto::wav::{parse_header, MAX_CHANNELS, MAX_RATE, MAX_SECONDS, MIN_RATE};
use proto::{Event, Request};

pub fn stt_seeds() -> Vec<Vec<u8>> {
    [
        r#"{"op":"transcribe","id":1,"wav":"/abs/x.wav","lang":"en","stream":false}"#,
        r#"{"op":"listen","id":2,"device":"default","lang":"it","max_wait_s":12.5}"#,
        r#"{"op":"devices","id":3}"#,
        r#"{"op":"quit"}"#,
        r#"{"event":"ready","model":"whisper-base","multilingual":true,"vad":true}"#,
        r#"{"event":"listening","id":2}"#,
        r#"{"event":"speech_start","id":2,"t":0.25}"#,
        r#"{"event":"level","id":2,"dbfs":-42.5}"#,
        r#"{"event":"partial","id":2,"text":"hello th"}"#,
        r#"{"event":"thinking","id":2,"t":2.75}"#,
        r#"{"event":"final","id":1,"text":"Hello.","segments":[{"start_s":0.0,"end_s":1.2,"text":"Hello."}],"audio_s":2.9,"elapsed_s":3.1,"end_to_final_s":0.4,"final_s":0.3}"#,
        r#"{"event":"devices","id":3,"devices":["default","hw:1,0"]}"#,
        r#"{"event":"error","id":1,"code":"bad_audio","message":"not a WAV file"}"#,
        r#"{"event":"error","code":"from_the_future","message":"?"}"#,
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect()
}

/// What parses writes back and reads back as the same value: the two sides
/// of the pipe never disagree about a line one of them wrote.
fn round_trip<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(v: &T) -> String {
    let line = serde_json::to_string(v).expect("a parsed value serialises");
    let back: T =
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("{line} does not read back: {e}"));
    assert_eq!(&back, v, "{line} reads back as something else");
    line
}

/// The variant's name, from its Debug form.
fn variant(v: &impl std::fmt::Debug) -> String {
    let d = format!("{v:?}");
    d.split([' ', '{', '('])
        .next()
        .unwrap_or_default()
        .to_string()
}

/// A serde error without what it quotes: a variant or a field name is the
/// input's own, and may hold quotes of its own.
fn gist(e: &serde_json::Error) -> String {
    let m = e.to_string();
    match m.find(['`', '"']) {
        Some(i) if !m.starts_with("expected") => m[..i].to_string(),
        _ => m,
    }
}

pub fn stt(text: &str) -> Outcome {
    let req = serde_json::from_str::<Request>(text);
    let ev = serde_json::from_str::<Event>(text);
    match (req, ev) {
        (Err(a), Err(b)) => Outcome::Refused(format!("request: {} event: {}", gist(&a), gist(&b))),
        (r, e) => {
            let r = r.ok().map(|r| {
                round_trip(&r);
                let _ = r.id();
                variant(&r)
            });
            let e = e.ok().map(|e| {
                round_trip(&e);
                let _ = e.id();
                variant(&e)
            });
            Outcome::Accepted(format!("{r:?} {e:?}"))
        }
    }
}

/// A WAV file: a `fmt ` chunk of `format`, a LIST chunk when `list` (a
/// reader has to step over it), and a `data` chunk declaring `declared`
/// bytes around `data`.
fn build_wav(
    format: u16,
    channels: u16,
    rate: u32,
    bits: u16,
    list: bool,
    declared: u32,
) -> Vec<u8> {
    let mut b = b"RIFF\0\0\0\0WAVE".to_vec();
    let extensible = format == 0xFFFE;
    b.extend_from_slice(b"fmt ");
    b.extend_from_slice(&(if extensible { 40u32 } else { 16 }).to_le_bytes());
    b.extend_from_slice(&format.to_le_bytes());
    b.extend_from_slice(&channels.to_le_bytes());
    b.extend_from_slice(&rate.to_le_bytes());
    let block = channels * bits / 8;
    b.extend_from_slice(&(rate * block as u32).to_le_bytes());
    b.extend_from_slice(&block.to_le_bytes());
    b.extend_from_slice(&bits.to_le_bytes());
    if extensible {
        b.extend_from_slice(&22u16.to_le_bytes());
        b.extend_from_slice(&bits.to_le_bytes());
        b.extend_from_slice(&3u32.to_le_bytes());
        b.extend_from_slice(&1u16.to_le_bytes());
        b.extend_from_slice(&[0; 14]);
    }
    if list {
        b.extend_from_slice(b"LIST\x05\0\0\0INFOx\0");
    }
    b.extend_from_slice(b"data");
    b.extend_from_slice(&declared.to_le_bytes());
    for i in 0..64u32 {
        b.extend_from_slice(&((i * 977) as u16).to_le_bytes());
    }
    let riff = (b.len() - 8) as u32;
    b[4..8].copy_from_slice(&riff.to_le_bytes());
    b
}

pub fn wav_seeds() -> Vec<Vec<u8>> {
    vec![
        build_wav(1, 1, 16_000, 16, false, 128),
        // espeak-ng into a pipe: the size unknown.
        build_wav(1, 1, 22_050, 16, true, 0xFFFF_FFFF),
        build_wav(0xFFFE, 2, 48_000, 24, false, 96),
        build_wav(3, 1, 44_100, 32, true, 0),
        build_wav(1, 32, 384_000, 8, false, 17),
        b"RIFF\x24\0\0\0WAVEdata\x04\0\0\0\0\0\0\0".to_vec(),
        b"RIFF\0\0\0\0WAVEfmt \x10\0\0\0".to_vec(),
    ]
}

/// The header reader (given the file's length, and as when only the first
/// MiB of a longer file was read) and the voices' reader on top of it: a
/// header accepted describes samples that lie inside the file.
pub fn wav(b: &[u8]) -> Outcome {
    let len = b.len() as u64;
    let whole = parse_header(b, len);
    for file_len in [0, len.saturating_sub(1), len + 1, 1 << 40, u64::MAX] {
        if let Ok(h) = parse_header(b, file_len) {
            assert!(
                h.data_offset <= b.len(),
                "samples start past the bytes read"
            );
            let _ = (h.frames(), h.seconds(), h.bytes_per_frame());
        }
    }
    let voice = tutor_models::tts::wav::parse_wav(b);
    match whole {
        Ok(h) => {
            assert!(
                h.data_offset + h.data_len <= b.len(),
                "data {}+{} past a file of {len} bytes",
                h.data_offset,
                h.data_len
            );
            assert!((MIN_RATE..=MAX_RATE).contains(&h.rate), "rate {}", h.rate);
            assert!((1..=MAX_CHANNELS).contains(&h.channels));
            assert!([8, 16, 24, 32].contains(&h.bits) && (!h.float || h.bits == 32));
            assert!(h.frames() as u64 <= MAX_SECONDS * h.rate as u64);
            if let Ok((samples, rate)) = &voice {
                assert_eq!(*rate, h.rate);
                assert_eq!(samples.len(), h.data_len / 2, "samples read");
            }
            Outcome::Accepted(format!(
                "{}ch {}bit float={} voice={} frames={}",
                h.channels.min(3),
                h.bits,
                h.float,
                voice.is_ok(),
                bucket(h.frames())
            ))
        }
        Err(e) => {
            assert!(voice.is_err(), "the voices read what the header refused");
            Outcome::Refused(e.0)
        }
    }
}

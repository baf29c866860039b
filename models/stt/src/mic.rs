//! Microphone capture through cpal, as 16 kHz mono chunks on a channel.
//! A machine without a sound card is normal here: it is an error with a
//! code the engine turns into "type instead", never a panic.

use crate::audio::{downmix, resample, AudioError, RATE};
use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use std::sync::mpsc;

pub fn devices() -> Vec<String> {
    let host = cpal::default_host();
    match host.input_devices() {
        Ok(ds) => ds.filter_map(|d| d.name().ok()).collect(),
        Err(_) => vec![],
    }
}

/// An open capture; dropping it stops the stream.
pub struct Capture {
    _stream: cpal::Stream,
    pub rx: mpsc::Receiver<Vec<f32>>,
}

pub fn open(name: Option<&str>) -> Result<Capture, AudioError> {
    let host = cpal::default_host();
    let device = match name {
        None => host
            .default_input_device()
            .ok_or_else(|| AudioError::NoDevice("no audio input device on this machine".into()))?,
        Some(want) => host
            .input_devices()
            .map_err(|e| AudioError::NoDevice(format!("no audio input devices: {e}")))?
            .find(|d| d.name().map(|n| n.contains(want)).unwrap_or(false))
            .ok_or_else(|| {
                AudioError::NoDevice(format!(
                    "no input device named like {want:?}; have: {}",
                    devices().join(", ")
                ))
            })?,
    };
    let config = device
        .default_input_config()
        .map_err(|e| AudioError::NoDevice(format!("input device has no usable config: {e}")))?;
    let channels = config.channels() as usize;
    let rate = config.sample_rate().0;
    let (tx, rx) = mpsc::channel();
    let err_fn = |e| eprintln!("tutor-stt: audio stream error: {e}");
    // Resample in 100 ms blocks: small enough for live endpointing.
    let block = (rate as usize / 10) * channels;
    let mut pending: Vec<f32> = Vec::with_capacity(block * 2);
    let mut push = move |data: &mut dyn Iterator<Item = f32>| {
        pending.extend(data);
        while pending.len() >= block {
            let frame: Vec<f32> = pending.drain(..block).collect();
            let mono = downmix(&frame, channels);
            let _ = tx.send(resample(&mono, rate, RATE));
        }
    };
    let stream = match config.sample_format() {
        cpal::SampleFormat::F32 => device.build_input_stream(
            &config.into(),
            move |d: &[f32], _: &_| push(&mut d.iter().copied()),
            err_fn,
            None,
        ),
        cpal::SampleFormat::I16 => device.build_input_stream(
            &config.into(),
            move |d: &[i16], _: &_| push(&mut d.iter().map(|s| *s as f32 / 32768.0)),
            err_fn,
            None,
        ),
        cpal::SampleFormat::U16 => device.build_input_stream(
            &config.into(),
            move |d: &[u16], _: &_| push(&mut d.iter().map(|s| (*s as f32 - 32768.0) / 32768.0)),
            err_fn,
            None,
        ),
        other => {
            return Err(AudioError::Device(format!(
                "unsupported sample format {other:?}"
            )))
        }
    }
    .map_err(|e| AudioError::Device(e.to_string()))?;
    stream
        .play()
        .map_err(|e| AudioError::Device(e.to_string()))?;
    Ok(Capture {
        _stream: stream,
        rx,
    })
}

//! Microphone capture through cpal, as 16 kHz mono chunks on a channel.
//! A machine without a sound card is normal here: it is an error with a
//! code the engine turns into "type instead", never a panic.

use crate::audio::{downmix, resample, AudioError, RATE};
use crate::echo::live::VoiceTrack;
use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

pub fn devices() -> Vec<String> {
    let host = cpal::default_host();
    match host.input_devices() {
        Ok(ds) => ds.filter_map(|d| d.name().ok()).collect(),
        Err(_) => vec![],
    }
}

/// An open capture; dropping it stops the stream. Each block comes with
/// the moment its last sample was heard, to match it with what the
/// loudspeaker was playing.
pub struct Capture {
    _stream: Option<cpal::Stream>,
    stop: Arc<AtomicBool>,
    pub rx: mpsc::Receiver<(Instant, Vec<f32>)>,
}

impl Drop for Capture {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// FAKE microphone (`--fake-mic`, for tests): a room where a recording of
/// the user plays from the first listen on, in real time, and where the
/// loudspeaker's sound (what the engine says it plays) reaches the
/// microphone `delay_s` late, `gain_db` loud, with two reflections. Half
/// of each is heard, so the sum does not clip.
pub struct FakeRoom {
    pub user: Vec<f32>,
    pub gain_db: f32,
    pub delay_s: f64,
    began: OnceLock<Instant>,
}

impl FakeRoom {
    pub fn new(user: Vec<f32>, gain_db: f32, delay_s: f64) -> Self {
        FakeRoom {
            user,
            gain_db,
            delay_s,
            began: OnceLock::new(),
        }
    }
}

/// Reflections of the fake room: (samples after the direct path, gain).
const REFLECTIONS: [(usize, f32); 2] = [(90, 0.4), (410, -0.2)];

pub fn open_fake(room: Arc<FakeRoom>, track: Arc<Mutex<VoiceTrack>>) -> Capture {
    let (tx, rx) = mpsc::channel();
    let stop = Arc::new(AtomicBool::new(false));
    let halt = stop.clone();
    let block = RATE as usize / 10;
    std::thread::spawn(move || {
        let t0 = *room.began.get_or_init(Instant::now);
        let gain = 10f32.powf(room.gain_db / 20.0);
        let tail = REFLECTIONS[1].0;
        let mut k = (t0.elapsed().as_secs_f64() * 10.0).ceil() as usize;
        while !halt.load(Ordering::SeqCst) {
            let due = t0 + Duration::from_secs_f64((k + 1) as f64 * 0.1);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            let heard = due
                .checked_sub(Duration::from_secs_f64(room.delay_s))
                .map(|end| track.lock().expect("voice track").span(end, block + tail))
                .unwrap_or_else(|| vec![0.0; block + tail]);
            let mic: Vec<f32> = (0..block)
                .map(|i| {
                    let user = room.user.get(k * block + i).copied().unwrap_or(0.0);
                    let mut echo = heard[i + tail];
                    for (d, g) in REFLECTIONS {
                        echo += g * heard[i + tail - d];
                    }
                    0.5 * user + 0.5 * gain * echo
                })
                .collect();
            if tx.send((due, mic)).is_err() {
                break;
            }
            k += 1;
        }
    });
    Capture {
        _stream: None,
        stop,
        rx,
    }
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
            // The block's last sample was heard before what is left over
            // from this callback.
            let left =
                Duration::from_secs_f64(pending.len() as f64 / (rate as usize * channels) as f64);
            let at = Instant::now()
                .checked_sub(left)
                .unwrap_or_else(Instant::now);
            let _ = tx.send((at, resample(&mono, rate, RATE)));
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
        _stream: Some(stream),
        stop: Arc::new(AtomicBool::new(false)),
        rx,
    })
}

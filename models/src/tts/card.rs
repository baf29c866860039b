//! The sound card (cpal, ALSA on Linux). The cpal stream lives on its own
//! thread (it is not `Send`); `play` queues samples, resampled to the
//! device's rate, and returns once they have been played. No card is an
//! error at `open`, so the caller can say so and speak elsewhere.

use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use std::collections::VecDeque;
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;
use tutor_engine::voice::{resample, AudioSink, Interrupter, VoiceError};

pub struct CardSink {
    name: String,
    rate: u32,
    queue: Arc<Mutex<VecDeque<f32>>>,
    stop: mpsc::Sender<()>,
}

fn err(message: String) -> VoiceError {
    VoiceError::Sink {
        sink: "sound card".into(),
        message,
    }
}

/// ALSA prints its own complaints to stderr when there is no card, over
/// whatever the terminal shows (the TUI, a prompt): while the device is
/// opened, stderr goes to /dev/null. The error cpal returns says enough.
fn quiet_stderr<T>(f: impl FnOnce() -> T) -> T {
    // SAFETY: plain fd juggling on fd 2; every descriptor opened is closed.
    unsafe {
        let saved = libc::dup(2);
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_WRONLY);
        if saved < 0 || null < 0 {
            return f();
        }
        libc::dup2(null, 2);
        let r = f();
        libc::dup2(saved, 2);
        libc::close(null);
        libc::close(saved);
        r
    }
}

impl CardSink {
    /// The default output, or the first whose name contains `device`.
    pub fn open(device: Option<&str>) -> Result<Self, VoiceError> {
        let queue = Arc::new(Mutex::new(VecDeque::<f32>::new()));
        let q = queue.clone();
        let want = device.map(str::to_lowercase);
        let (ready_tx, ready) = mpsc::channel();
        let (stop, stopped) = mpsc::channel::<()>();
        std::thread::Builder::new()
            .name("sound-card".into())
            .spawn(move || {
                let start = || -> Result<(cpal::Stream, String, u32), String> {
                    let host = cpal::default_host();
                    let dev = match &want {
                        None => host.default_output_device(),
                        Some(w) => host.output_devices().map_err(|e| e.to_string())?.find(|d| {
                            d.name()
                                .map(|n| n.to_lowercase().contains(w))
                                .unwrap_or(false)
                        }),
                    }
                    .ok_or_else(|| "no sound card (no output device)".to_string())?;
                    let name = dev.name().unwrap_or_else(|_| "output".into());
                    let cfg = dev
                        .default_output_config()
                        .map_err(|e| format!("cannot use output {name:?}: {e}"))?;
                    let channels = cfg.channels() as usize;
                    let rate = cfg.sample_rate().0;
                    let stream = dev
                        .build_output_stream(
                            &cfg.config(),
                            move |out: &mut [f32], _| {
                                let mut q = q.lock().expect("audio queue");
                                for frame in out.chunks_mut(channels) {
                                    let s = q.pop_front().unwrap_or(0.0);
                                    frame.iter_mut().for_each(|x| *x = s);
                                }
                            },
                            |e| tracing::warn!(error = %e, "sound card stream error"),
                            None,
                        )
                        .map_err(|e| e.to_string())?;
                    stream.play().map_err(|e| e.to_string())?;
                    Ok((stream, name, rate))
                };
                match quiet_stderr(start) {
                    Ok((stream, name, rate)) => {
                        let _ = ready_tx.send(Ok((name, rate)));
                        let _ = stopped.recv();
                        drop(stream);
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                    }
                }
            })
            .map_err(|e| err(e.to_string()))?;
        let (name, rate) = ready
            .recv_timeout(Duration::from_secs(5))
            .map_err(|_| err("the sound card did not answer".into()))?
            .map_err(err)?;
        Ok(Self {
            name,
            rate,
            queue,
            stop,
        })
    }
}

impl AudioSink for CardSink {
    fn name(&self) -> String {
        format!("sound card {}", self.name)
    }

    fn play(&mut self, audio: &[f32], rate: u32) -> Result<(), VoiceError> {
        let a = resample(audio, rate, self.rate);
        self.queue.lock().expect("audio queue").extend(a);
        while !self.queue.lock().expect("audio queue").is_empty() {
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }

    /// What is queued and not yet played is dropped: `play` returns within
    /// 10 ms and the card plays silence.
    fn interrupter(&self) -> Option<Interrupter> {
        let q = self.queue.clone();
        Some(std::sync::Arc::new(move || {
            q.lock().expect("audio queue").clear()
        }))
    }
}

impl Drop for CardSink {
    fn drop(&mut self) {
        let _ = self.stop.send(());
    }
}

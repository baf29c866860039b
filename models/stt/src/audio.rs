//! Audio in: WAV files and microphones, as 16 kHz mono f32.

use std::path::Path;

pub const RATE: u32 = 16_000;

#[derive(Debug, thiserror::Error)]
pub enum AudioError {
    #[error("{path}: {message}")]
    Wav { path: String, message: String },
    #[error("{0}")]
    NoDevice(String),
    #[error("audio device: {0}")]
    Device(String),
}

/// Read a WAV file (PCM 8/16/24/32-bit or float, any rate, any channels).
pub fn read_wav(path: &Path) -> Result<Vec<f32>, AudioError> {
    let err = |message: String| AudioError::Wav {
        path: path.display().to_string(),
        message,
    };
    // The header is checked first (rate, channels, sample size, length
    // within named limits): hound takes a 0 Hz or 0-channel file as given.
    tutor_stt_protocol::wav::read_header(path).map_err(|e| err(e.to_string()))?;
    let mut r = hound::WavReader::open(path).map_err(|e| err(e.to_string()))?;
    let spec = r.spec();
    // And hound's own reading of it, should the two readers ever differ.
    tutor_stt_protocol::wav::check_spec(spec.sample_rate, spec.channels)
        .map_err(|e| err(e.to_string()))?;
    let samples: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => r
            .samples::<f32>()
            .collect::<Result<_, _>>()
            .map_err(|e| err(e.to_string()))?,
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample - 1)) as f32;
            r.samples::<i32>()
                .map(|s| s.map(|v| v as f32 * scale))
                .collect::<Result<_, _>>()
                .map_err(|e| err(e.to_string()))?
        }
    };
    let mono = downmix(&samples, spec.channels as usize);
    Ok(resample(&mono, spec.sample_rate, RATE))
}

pub fn downmix(samples: &[f32], channels: usize) -> Vec<f32> {
    if channels == 1 {
        return samples.to_vec();
    }
    samples
        .chunks(channels)
        .map(|c| c.iter().sum::<f32>() / channels as f32)
        .collect()
}

/// Linear resampling, after a box filter as wide as the decimation ratio when
/// going down so that the higher frequencies do not fold into speech.
pub fn resample(x: &[f32], from: u32, to: u32) -> Vec<f32> {
    if from == to || x.is_empty() {
        return x.to_vec();
    }
    let ratio = from as f64 / to as f64;
    let smoothed: Vec<f32>;
    let src = if ratio > 1.0 {
        let w = ratio.round().max(1.0) as usize;
        let mut acc = 0.0f32;
        let mut out = Vec::with_capacity(x.len());
        for i in 0..x.len() {
            acc += x[i];
            if i >= w {
                acc -= x[i - w];
            }
            out.push(acc / (i + 1).min(w) as f32);
        }
        smoothed = out;
        &smoothed[..]
    } else {
        x
    };
    let n = ((x.len() as f64) / ratio).floor() as usize;
    (0..n)
        .map(|i| {
            let p = i as f64 * ratio;
            let j = p.floor() as usize;
            let f = (p - j as f64) as f32;
            let a = src[j.min(src.len() - 1)];
            let b = src[(j + 1).min(src.len() - 1)];
            a + (b - a) * f
        })
        .collect()
}

/// RMS loudness in dBFS over windows of `window` samples (1600 at 16 kHz
/// is 100 ms): one figure per full window.
pub struct Meter {
    window: usize,
    sum: f64,
    n: usize,
}

impl Meter {
    pub fn new(window: usize) -> Self {
        Meter {
            window: window.max(1),
            sum: 0.0,
            n: 0,
        }
    }

    /// The level of the last window this block completed, if any.
    pub fn push(&mut self, block: &[f32]) -> Option<f64> {
        let mut last = None;
        for s in block {
            self.sum += (*s as f64) * (*s as f64);
            self.n += 1;
            if self.n == self.window {
                let rms = (self.sum / self.n as f64).sqrt();
                last = Some((20.0 * rms.max(1e-6).log10() * 10.0).round() / 10.0);
                self.sum = 0.0;
                self.n = 0;
            }
        }
        last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_meter_reads_dbfs_per_window() {
        let mut m = Meter::new(4);
        assert_eq!(m.push(&[0.5, -0.5]), None);
        assert_eq!(m.push(&[0.5, -0.5, 0.0]), Some(-6.0));
        let quiet = m.push(&[0.0; 7]);
        assert_eq!(quiet, Some(-120.0), "silence is the floor");
    }

    #[test]
    fn resampling_keeps_duration_and_a_low_tone() {
        let from = 48_000;
        let x: Vec<f32> = (0..from)
            .map(|i| (i as f32 / from as f32 * 440.0 * std::f32::consts::TAU).sin())
            .collect();
        let y = resample(&x, from, RATE);
        assert_eq!(y.len(), RATE as usize);
        let rms = (y.iter().map(|v| v * v).sum::<f32>() / y.len() as f32).sqrt();
        assert!((rms - 0.707).abs() < 0.05, "rms {rms}");
    }

    #[test]
    fn downmix_averages_channels() {
        assert_eq!(downmix(&[1.0, 0.0, 0.5, 0.5], 2), vec![0.5, 0.5]);
    }
}

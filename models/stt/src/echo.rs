//! The tutor's own voice taken out of what the microphone hears. The
//! speaker knows exactly what it played and when (the reference); what the
//! microphone picks up of it is that signal delayed (the output buffer, the
//! air) and coloured (the loudspeaker, the room). An adaptive filter learns
//! that path and subtracts its estimate, so a user who talks over the tutor
//! is still heard and the tutor's words do not reach the transcript.
//!
//! Two filters (Ochiai's scheme): a background one adapts on every block;
//! the foreground one, which gives the output, takes the background's taps
//! only over a block where they cancel better. While the
//! user talks (double talk) the background wanders and is not copied, so
//! the output does not degrade; no talk detector is needed. The bulk delay
//! is found first by cross-correlation, so the taps cover only the room. A
//! post-filter then takes down, bin by bin, what the leak estimate says is
//! left of the echo.

/// Taps of the room filter: 128 ms at 16 kHz (a room's early echo and the
/// start of its tail; 256 ms diverged on the test room).
pub const TAPS: usize = 2048;
/// Longest delay looked for between the reference and its echo.
pub const MAX_DELAY_S: f64 = 0.5;
/// The filter starts this many samples before the bulk delay, for paths
/// whose first reflection is a little early of the correlation's peak.
const LEAD: usize = 64;
const MU: f32 = 0.5;
/// The post-filter: how much more residual echo to assume than the leak
/// estimate says, and the deepest a bin is taken down (−26 dB).
const POST_OVER: f32 = 3.0;
const POST_FLOOR: f32 = 0.05;
/// Blocks of the voice heard with a fixed step before the step follows the
/// leak estimate (0.3 s): the estimate needs a filter to estimate from.
const WARM_BLOCKS: usize = 20;

pub mod live;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::collections::VecDeque;
use std::sync::Arc;

/// Where the reference's echo sits in the recording: the lag (samples) with
/// the strongest normalised correlation, found on a 4 kHz copy and refined
/// at full rate; `None` when nothing correlates (the voice was not heard).
pub fn estimate_delay(mic: &[f32], reference: &[f32], max_lag: usize) -> Option<usize> {
    let down =
        |x: &[f32]| -> Vec<f32> { x.chunks(4).map(|c| c.iter().sum::<f32>() / 4.0).collect() };
    let (m4, r4) = (down(mic), down(reference));
    let coarse = best_lag(&m4, &r4, 0, max_lag / 4 + 1)?;
    let lo = (coarse.0 * 4).saturating_sub(8);
    let (lag, score) = best_lag(mic, reference, lo, lo + 17)?;
    (score > 0.1).then_some(lag)
}

/// The lag in `[from, to)` that best lines up `reference` inside `mic`,
/// and its normalised correlation.
fn best_lag(mic: &[f32], reference: &[f32], from: usize, to: usize) -> Option<(usize, f32)> {
    let r_energy: f32 = reference.iter().map(|x| x * x).sum();
    if r_energy <= 1e-9 {
        return None;
    }
    let mut best: Option<(usize, f32)> = None;
    for lag in from..to {
        if lag >= mic.len() {
            break;
        }
        let n = reference.len().min(mic.len() - lag);
        let (mut dot, mut m_energy) = (0.0f32, 0.0f32);
        for i in 0..n {
            dot += mic[lag + i] * reference[i];
            m_energy += mic[lag + i] * mic[lag + i];
        }
        let score = dot / (r_energy.sqrt() * m_energy.sqrt() + 1e-9);
        if best.is_none_or(|b| score > b.1) {
            best = Some((lag, score));
        }
    }
    best
}

/// Samples a block: 16 ms at 16 kHz; the filter works a block at a time.
const N: usize = 256;
/// Blocks of room the filter covers: N × P = [`TAPS`] samples.
const P: usize = TAPS / N;

type C = Complex<f32>;

/// One canceller for one microphone and one loudspeaker: its taps carry over
/// from sentence to sentence, as the room does. A partitioned-block
/// frequency-domain filter (overlap-save, gradient constrained): each
/// frequency bin is normalised by its own power, so the coloured spectrum of
/// speech converges as fast as white noise would.
pub struct EchoCanceller {
    fore: Vec<Vec<C>>,
    back: Vec<Vec<C>>,
    /// Spectra of the last P reference blocks (each with the block before
    /// it), newest first.
    xs: VecDeque<Vec<C>>,
    /// Reference power a bin, smoothed.
    power: Vec<f32>,
    prev: Vec<f32>,
    /// Smoothed error × estimate and estimate power, for the leak.
    pey: f32,
    pyy: f32,
    /// Blocks of the voice heard so far: until enough, a fixed step.
    heard: usize,
    /// The leak estimate: the share of the echo estimate's power left in
    /// the error.
    leak: f32,
    /// The post-filter's previous block (error, echo estimate), its
    /// overlap-add tail, and its window.
    post_e: Vec<f32>,
    post_y: Vec<f32>,
    ola: Vec<f32>,
    window: Vec<f32>,
    fft: Arc<dyn Fft<f32>>,
    ifft: Arc<dyn Fft<f32>>,
}

impl Default for EchoCanceller {
    fn default() -> Self {
        let mut planner = FftPlanner::new();
        let zero = vec![C::new(0.0, 0.0); 2 * N];
        EchoCanceller {
            fore: vec![zero.clone(); P],
            back: vec![zero.clone(); P],
            xs: (0..P).map(|_| zero.clone()).collect(),
            power: vec![0.0; 2 * N],
            prev: vec![0.0; N],
            pey: 0.0,
            pyy: 0.0,
            heard: 0,
            leak: 1.0,
            post_e: vec![0.0; N],
            post_y: vec![0.0; N],
            ola: vec![0.0; N],
            // Periodic square-root Hann: analysis times synthesis sums to 1
            // at half overlap.
            window: (0..2 * N)
                .map(|i| (std::f32::consts::PI * i as f32 / (2 * N) as f32).sin())
                .collect(),
            fft: planner.plan_fft_forward(2 * N),
            ifft: planner.plan_fft_inverse(2 * N),
        }
    }
}

impl EchoCanceller {
    /// A new stream through the same room: what the filter has seen of the
    /// old one is forgotten, its taps are kept.
    pub fn new_stream(&mut self) {
        let zero = vec![C::new(0.0, 0.0); 2 * N];
        self.xs = (0..P).map(|_| zero.clone()).collect();
        self.prev = vec![0.0; N];
        self.post_e = vec![0.0; N];
        self.post_y = vec![0.0; N];
        self.ola = vec![0.0; N];
    }

    /// `mic` with the echo of `reference` taken out; `reference[0]` was
    /// played at `mic[at]` (before the room's delay). Samples before the
    /// voice and after its echo has died pass through unchanged.
    pub fn cancel(&mut self, mic: &[f32], reference: &[f32], at: usize) -> Vec<f32> {
        let max_lag = (MAX_DELAY_S * 16_000.0) as usize;
        let window = &mic[at.min(mic.len())..];
        let Some(lag) = estimate_delay(window, reference, max_lag) else {
            return mic.to_vec();
        };
        // The reference reaches the filter up to LEAD samples before its
        // echo reaches the microphone: the direct path lands on tap
        // min(lag, LEAD), the room's reflections on the taps after it.
        let start = at + lag.saturating_sub(LEAD);
        let mut out = mic.to_vec();
        let end = (start + reference.len() + TAPS).min(mic.len());
        // The post-filter's frames overlap by a block: it starts from the
        // microphone's own block before `start`, and gives each block one
        // block late (the first, incomplete, is not used; the last goes out
        // without it).
        self.post_e = match start.checked_sub(N) {
            Some(s0) => mic[s0..start].to_vec(),
            None => vec![0.0; N],
        };
        self.post_y = vec![0.0; N];
        self.ola = vec![0.0; N];
        let mut n = start;
        let mut last: Option<Vec<f32>> = None;
        while n + N <= end {
            let x: Vec<f32> = (n..n + N)
                .map(|i| reference.get(i - start).copied().unwrap_or(0.0))
                .collect();
            let (e, y) = self.block(&x, &mic[n..n + N]);
            let post = self.post_filter(&e, &y);
            if last.is_some() {
                out[n - N..n].copy_from_slice(&post);
            }
            last = Some(e);
            n += N;
        }
        if let Some(e) = last {
            out[n - N..n].copy_from_slice(&e);
        }
        out
    }

    /// What the linear filter leaves of the echo (the room's tail beyond
    /// the taps, a filter still learning) is taken down a bin at a time:
    /// where the leak times the echo estimate explains the error, the bin
    /// is attenuated (spectral subtraction, at most [`POST_FLOOR`]); where
    /// the user talks, the error is much larger than that and passes.
    /// Frames of two blocks, square-root Hann windows, overlap-add.
    fn post_filter(&mut self, e: &[f32], y: &[f32]) -> Vec<f32> {
        let frame = |prev: &[f32], cur: &[f32], w: &[f32]| -> Vec<C> {
            prev.iter()
                .chain(cur)
                .zip(w)
                .map(|(v, w)| C::new(v * w, 0.0))
                .collect()
        };
        let mut fe = frame(&self.post_e, e, &self.window);
        let mut fy = frame(&self.post_y, y, &self.window);
        self.post_e.copy_from_slice(e);
        self.post_y.copy_from_slice(y);
        self.fft.process(&mut fe);
        self.fft.process(&mut fy);
        for k in 0..2 * N {
            let pe = fe[k].norm_sqr();
            let r = POST_OVER * self.leak * fy[k].norm_sqr();
            let g = (1.0 - r / (pe + 1e-12)).max(POST_FLOOR);
            fe[k] *= g;
        }
        self.ifft.process(&mut fe);
        let scale = 1.0 / (2 * N) as f32;
        let out: Vec<f32> = (0..N)
            .map(|i| self.ola[i] + fe[i].re * scale * self.window[i])
            .collect();
        for i in 0..N {
            self.ola[i] = fe[N + i].re * scale * self.window[N + i];
        }
        out
    }

    /// One block: the reference `x` played and the microphone's `d`; gives
    /// `d` less the better filter's echo estimate, and that estimate; adapts.
    fn block(&mut self, x: &[f32], d: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let mut buf: Vec<C> = self.prev.iter().chain(x).map(|&v| C::new(v, 0.0)).collect();
        self.prev.copy_from_slice(x);
        self.fft.process(&mut buf);
        self.xs.pop_back();
        self.xs.push_front(buf);
        for (k, p) in self.power.iter_mut().enumerate() {
            let now: f32 = self.xs[0][k].norm_sqr();
            *p = 0.7 * *p + 0.3 * now;
        }
        let (ef, yf) = self.error(&self.fore, d);
        let (eb, yb) = self.error(&self.back, d);
        let energy = |e: &[f32]| e.iter().map(|v| v * v).sum::<f32>();
        let (f, b) = (energy(&ef), energy(&eb));
        // How much echo is left in the error (Valin's leak estimate): the
        // part of the error that correlates with the echo estimate. Where
        // the error is mostly something else (the user talking over the
        // voice) the step shrinks, so double talk does not undo the room.
        let x_energy = energy(x);
        let (ey, yy): (f32, f32) = eb
            .iter()
            .zip(&yb)
            .fold((0.0, 0.0), |(a, c), (e, y)| (a + e * y, c + y * y));
        self.pey = 0.95 * self.pey + 0.05 * ey.abs();
        self.pyy = 0.95 * self.pyy + 0.05 * yy;
        if x_energy > 1e-7 * N as f32 {
            self.heard += 1;
        }
        self.leak = (self.pey / (self.pyy + 1e-9)).clamp(0.005, 1.0);
        let mu = if self.heard < WARM_BLOCKS {
            MU
        } else {
            (self.leak * yy / (b + 1e-9)).clamp(0.0, MU)
        };
        // The background learns from every block.
        if x_energy > 1e-9 {
            self.adapt(&eb, mu);
        }
        if b < f {
            self.fore.clone_from(&self.back);
        } else if b > 4.0 * f + 1e-9 {
            // Lost in double talk: start again from what works.
            self.back.clone_from(&self.fore);
        }
        if b < f {
            (eb, yb)
        } else {
            (ef, yf)
        }
    }

    /// `d` less `w`'s echo estimate for the newest block.
    fn error(&self, w: &[Vec<C>], d: &[f32]) -> (Vec<f32>, Vec<f32>) {
        let mut y = vec![C::new(0.0, 0.0); 2 * N];
        for (wp, xp) in w.iter().zip(&self.xs) {
            for k in 0..2 * N {
                y[k] += wp[k] * xp[k];
            }
        }
        self.ifft.process(&mut y);
        let scale = 1.0 / (2 * N) as f32;
        let y: Vec<f32> = (0..N).map(|i| y[N + i].re * scale).collect();
        ((0..N).map(|i| d[i] - y[i]).collect(), y)
    }

    fn adapt(&mut self, e: &[f32], mu: f32) {
        let mut big_e: Vec<C> = std::iter::repeat_n(0.0, N)
            .chain(e.iter().copied())
            .map(|v| C::new(v, 0.0))
            .collect();
        self.fft.process(&mut big_e);
        let floor = self.power.iter().sum::<f32>() / (2 * N) as f32 * 1e-3 + 1e-6;
        let scale = 1.0 / (2 * N) as f32;
        for (wp, xp) in self.back.iter_mut().zip(&self.xs) {
            let mut g: Vec<C> = (0..2 * N)
                .map(|k| xp[k].conj() * big_e[k] * (mu / (P as f32 * self.power[k] + floor)))
                .collect();
            // The gradient constraint: only the first N taps are a filter's.
            self.ifft.process(&mut g);
            for v in g[N..].iter_mut() {
                *v = C::new(0.0, 0.0);
            }
            for v in g[..N].iter_mut() {
                *v *= scale;
            }
            self.fft.process(&mut g);
            for k in 0..2 * N {
                wp[k] += g[k];
            }
        }
    }
}

#[cfg(test)]
mod tests_support {

    /// Speech-like noise: a seeded random walk through a few formants.
    pub fn voice(seed: u64, n: usize) -> Vec<f32> {
        let mut s = seed;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 33) as f32 / (1u64 << 31) as f32) - 0.5
        };
        let mut y = vec![0.0f32; n];
        let (mut a, mut b) = (0.0f32, 0.0f32);
        for (i, v) in y.iter_mut().enumerate() {
            let e = rnd();
            let c = a * 1.6 - b * 0.8 + e;
            b = a;
            a = c;
            // Syllables: on 0.2 s, off 0.1 s.
            let on = (i % 4800) < 3200;
            *v = if on { c * 0.05 } else { 0.0 };
        }
        y
    }

    pub fn energy(x: &[f32]) -> f32 {
        x.iter().map(|v| v * v).sum::<f32>() / x.len().max(1) as f32
    }

    /// A room: the direct path and two reflections.
    pub fn room(reference: &[f32], delay: usize, gain: f32, len: usize) -> Vec<f32> {
        let mut y = vec![0.0f32; len];
        for (i, &r) in reference.iter().enumerate() {
            for (d, g) in [
                (delay, gain),
                (delay + 90, gain * 0.4),
                (delay + 410, gain * -0.2),
            ] {
                if i + d < len {
                    y[i + d] += r * g;
                }
            }
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::tests_support::*;
    use super::*;

    #[test]
    fn the_delay_is_found_and_nothing_is_found_in_silence() {
        let r = voice(1, 16_000);
        let mic = room(&r, 1_234, 0.8, 24_000);
        let d = estimate_delay(&mic, &r, 8_000).unwrap();
        assert!((d as i64 - 1_234).abs() <= 2, "{d}");
        assert_eq!(estimate_delay(&vec![0.0; 24_000], &r, 8_000), None);
    }

    #[test]
    fn the_echo_is_taken_out_and_the_user_talking_over_it_is_kept() {
        let n = 48_000;
        let tutor = voice(7, 40_000);
        let user = voice(99, n);
        let echo = room(&tutor, 800, 1.0, n);
        // The user starts talking over the tutor after one second.
        let mic: Vec<f32> = (0..n)
            .map(|i| echo[i] + if i >= 16_000 { user[i] } else { 0.0 })
            .collect();
        let mut ec = EchoCanceller::default();
        // A first sentence teaches the room; the second is the one measured
        // (the taps carry over, as on the robot).
        ec.cancel(&mic, &tutor, 0);
        let out = ec.cancel(&mic, &tutor, 0);
        let alone = 0..16_000;
        let erle = 10.0 * (energy(&mic[alone.clone()]) / energy(&out[alone]).max(1e-12)).log10();
        eprintln!("echo alone {erle:.1} dB down");
        // Measured 27.2 dB (19.9 without the post-filter); the Piper test in
        // tests/speech.rs is the one that says whether it is enough.
        assert!(erle > 15.0, "echo only {erle:.1} dB down");
        // Over the double talk, what is left is the user's voice.
        let talk = 16_000..n;
        let residue: Vec<f32> = talk.clone().map(|i| out[i] - user[i]).collect();
        let sir = 10.0 * (energy(&user[talk]) / energy(&residue).max(1e-12)).log10();
        eprintln!("double talk: the user {sir:.1} dB above the echo left");
        // Measured 12.5 dB: the post-filter takes some of the user's voice
        // with the echo (20.3 dB without it, which let Piper's words in).
        assert!(
            sir > 10.0,
            "user's voice only {sir:.1} dB above the echo left"
        );
    }
}

//! The echo canceller on a live microphone. The engine sends what the
//! loudspeaker plays as it plays it ([`VoiceTrack`]); each block the
//! microphone delivers is matched by time with what was playing then, and
//! [`LiveEcho`] takes the voice out before the endpointer hears anything.
//! Unlike a file, nothing of the future is known: the room's delay is
//! looked for on the last second and a half as the voice goes on, and the
//! taps carry over from one sentence (and one listen) to the next.

use super::{estimate_delay, EchoCanceller, LEAD, MAX_DELAY_S, N, TAPS};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

const RATE: usize = 16_000;
/// Raw microphone kept for the delay search: the reference's first second
/// is looked for in it, up to [`MAX_DELAY_S`] late.
const HIST: usize = RATE * 3 / 2;
/// Voice heard before the delay is first looked for, and between looks
/// (the output latency of a sound card changes when it is reopened).
const LOOK_AFTER: usize = RATE;
const LOOK_AGAIN: usize = RATE * 4;
/// Blocks of voice the filter learns from before its output is trusted
/// while the voice plays (0.8 s): until then the microphone is not heard
/// over the voice (gated), so the first words of the first sentence a
/// session speaks cannot be talked over, and its echo never starts a turn.
const TRAIN_BLOCKS: usize = 50;
/// A block whose mean square is under this is not voice (−70 dBFS).
const VOICED: f32 = 1e-7;
/// While the voice plays, a block whose output is under a twentieth of
/// the loudest the microphone heard in the last half second (13 dB down)
/// is echo left over, not the user, and is taken down 30 dB more: what the
/// filter still misses in the voice's soft parts (a sound it has not
/// learnt, the room's tail; 30–40 dB under the voice, but speech to Silero
/// over a silent room) must not reach the endpointer as speech. It started
/// turns 3.6–6.4 s into the voice in 3 of 8 runs before this. A user who
/// talks over the voice about as loud as it reaches the microphone (or
/// louder) passes, and the next 0.25 s pass with them (the soft ends of
/// words); one much quieter than the voice is not heard over it.
const RESIDUE: f32 = 0.05;
/// For the half second after [`TRAIN_BLOCKS`], the filter is still
/// converging (10–13 dB down where it ends up 30–40), and its residue was
/// over [`RESIDUE`] in 5 of 8 runs, passing a quarter second of the voice
/// to the endpointer each time; then a block must be a quarter as loud as
/// the loudest heard to be the user (a user about as loud as the voice is
/// half).
const SETTLE_BLOCKS: usize = 30;
const RESIDUE_SETTLING: f32 = 0.25;
const RESIDUE_GAIN: f32 = 0.03;
/// The loudness envelope's fall a block: 10 dB in half a second.
const ENVELOPE_FALL: f32 = 0.928;
const TALK_HOLD: usize = 16;

fn mean_square(x: &[f32]) -> f32 {
    x.iter().map(|v| v * v).sum::<f32>() / x.len().max(1) as f32
}

/// What the loudspeaker played, and when, as the engine reported it. A
/// clip that arrives while the one before is still playing is queued after
/// it, as a sound card's buffer would.
#[derive(Default)]
pub struct VoiceTrack {
    clips: VecDeque<(Instant, Vec<f32>)>,
}

fn seconds(n: usize) -> Duration {
    Duration::from_secs_f64(n as f64 / RATE as f64)
}

impl VoiceTrack {
    pub fn played(&mut self, at: Instant, samples: Vec<f32>) {
        let start = match self.clips.back() {
            Some((s, c)) if *s + seconds(c.len()) > at => *s + seconds(c.len()),
            _ => at,
        };
        self.clips.push_back((start, samples));
        while let Some((s, c)) = self.clips.front() {
            if *s + seconds(c.len()) + Duration::from_secs(5) < at {
                self.clips.pop_front();
            } else {
                break;
            }
        }
    }

    /// Nothing after `at` is played.
    pub fn silenced(&mut self, at: Instant) {
        self.clips.retain(|(s, _)| *s < at);
        if let Some((s, c)) = self.clips.back_mut() {
            let keep = (at.duration_since(*s).as_secs_f64() * RATE as f64) as usize;
            c.truncate(keep);
        }
    }

    /// The `n` samples played up to `end` (silence where nothing played).
    pub fn span(&self, end: Instant, n: usize) -> Vec<f32> {
        let mut out = vec![0.0; n];
        let Some(start) = end.checked_sub(seconds(n)) else {
            return out;
        };
        for (s, c) in &self.clips {
            // Where the clip starts, in samples from `start` (may be < 0).
            let off = if *s >= start {
                (s.duration_since(start).as_secs_f64() * RATE as f64).round() as i64
            } else {
                -((start.duration_since(*s).as_secs_f64() * RATE as f64).round() as i64)
            };
            for (i, v) in out.iter_mut().enumerate() {
                let j = i as i64 - off;
                if j >= 0 && (j as usize) < c.len() {
                    *v += c[j as usize];
                }
            }
        }
        out
    }
}

/// One canceller on one live microphone.
pub struct LiveEcho {
    ec: EchoCanceller,
    /// The reference is held back this many samples before the filter
    /// sees it: the room's delay less [`LEAD`].
    hold: usize,
    /// The room's delay, once found.
    lag: Option<usize>,
    /// Looks in a row that found nothing (see [`LiveEcho::deaf`]).
    misses: usize,
    line: VecDeque<f32>,
    mic_in: Vec<f32>,
    ref_in: Vec<f32>,
    mic_hist: VecDeque<f32>,
    ref_hist: VecDeque<f32>,
    voiced_since_look: usize,
    trained: usize,
    /// Samples since the filter's reference last had voice.
    quiet: usize,
    /// The microphone block the canceller's output comes from (one late).
    heard: Vec<f32>,
    /// Blocks still passed whole after the user was last heard over the
    /// voice.
    talk: usize,
    /// The microphone's recent loudest (mean square, falling).
    envelope: f32,
    /// Off: blocks pass as they are (the reference run).
    pub enabled: bool,
}

impl Default for LiveEcho {
    fn default() -> Self {
        LiveEcho {
            ec: EchoCanceller::default(),
            hold: 0,
            lag: None,
            misses: 0,
            line: VecDeque::new(),
            mic_in: vec![],
            ref_in: vec![],
            mic_hist: VecDeque::new(),
            ref_hist: VecDeque::new(),
            voiced_since_look: 0,
            trained: 0,
            quiet: usize::MAX / 2,
            heard: vec![0.0; N],
            talk: 0,
            envelope: 0.0,
            enabled: true,
        }
    }
}

impl LiveEcho {
    /// The microphone was closed and is open again: the stream starts anew,
    /// the room (taps, delay) is the same.
    pub fn reopen(&mut self) {
        self.ec.new_stream();
        self.line = std::iter::repeat_n(0.0, self.hold).collect();
        self.mic_in.clear();
        self.ref_in.clear();
        self.mic_hist.clear();
        self.ref_hist.clear();
        self.voiced_since_look = 0;
        self.quiet = usize::MAX / 2;
        self.heard = vec![0.0; N];
        self.talk = 0;
        self.envelope = 0.0;
    }

    /// The microphone does not hear the voice (nothing to take out; it
    /// passes as it is). One look can fail (the user talking over the
    /// voice, a quiet second): only three in a row, before any delay was
    /// found, say so.
    fn deaf(&self) -> bool {
        self.lag.is_none() && self.misses >= 3
    }

    /// The room's delay, once found (samples).
    #[cfg(test)]
    pub fn delay(&self) -> Option<usize> {
        self.lag
    }

    /// `mic` with the voice taken out; `reference` is what played over the
    /// same span. Comes out one block (16 ms) late.
    pub fn push(&mut self, mic: &[f32], reference: &[f32]) -> Vec<f32> {
        if !self.enabled {
            return mic.to_vec();
        }
        self.mic_in.extend_from_slice(mic);
        self.ref_in.extend_from_slice(reference);
        let mut out = Vec::with_capacity(self.mic_in.len());
        while self.mic_in.len() >= N && self.ref_in.len() >= N {
            let d: Vec<f32> = self.mic_in.drain(..N).collect();
            let r: Vec<f32> = self.ref_in.drain(..N).collect();
            out.extend(self.block(&d, &r));
        }
        out
    }

    fn block(&mut self, d: &[f32], r: &[f32]) -> Vec<f32> {
        self.mic_hist.extend(d);
        self.ref_hist.extend(r);
        while self.mic_hist.len() > HIST {
            self.mic_hist.pop_front();
            self.ref_hist.pop_front();
        }
        if mean_square(r) > VOICED {
            self.voiced_since_look += N;
        }
        let due = if self.lag.is_some() || self.deaf() {
            LOOK_AGAIN
        } else {
            LOOK_AFTER
        };
        if self.voiced_since_look >= due && self.mic_hist.len() == HIST {
            self.look_for_delay();
        }
        self.line.extend(r);
        let x: Vec<f32> = self.line.drain(..N).collect();
        if mean_square(&x) > VOICED {
            self.quiet = 0;
            self.trained += 1;
        } else {
            self.quiet = self.quiet.saturating_add(N);
        }
        let (e, y) = self.ec.block(&x, d);
        let mut out = self.ec.post_filter(&e, &y);
        let heard = std::mem::replace(&mut self.heard, d.to_vec());
        self.envelope = (self.envelope * ENVELOPE_FALL).max(mean_square(&heard));
        let echo_due = self.quiet < TAPS + N;
        let deaf = self.deaf();
        let learning = (self.lag.is_none() && !deaf) || self.trained < TRAIN_BLOCKS;
        if deaf || !echo_due {
            self.talk = 0;
            return out;
        }
        if learning {
            return vec![0.0; N];
        }
        let residue = if self.trained < TRAIN_BLOCKS + SETTLE_BLOCKS {
            RESIDUE_SETTLING
        } else {
            RESIDUE
        };
        if mean_square(&out) >= residue * self.envelope {
            self.talk = TALK_HOLD;
        } else {
            self.talk = self.talk.saturating_sub(1);
        }
        if self.talk == 0 {
            out.iter_mut().for_each(|v| *v *= RESIDUE_GAIN);
        }
        out
    }

    /// Where the reference's first second sits in the microphone's last
    /// second and a half. A delay that leaves the taps too little of the
    /// room after the direct path starts the filter again at it.
    fn look_for_delay(&mut self) {
        self.voiced_since_look = 0;
        let max_lag = (MAX_DELAY_S * RATE as f64) as usize;
        let mic: Vec<f32> = self.mic_hist.iter().copied().collect();
        let reference: Vec<f32> = self.ref_hist.iter().take(HIST - max_lag).copied().collect();
        let Some(lag) = estimate_delay(&mic, &reference, max_lag) else {
            self.misses += 1;
            return;
        };
        self.misses = 0;
        self.lag = Some(lag);
        let covered = lag >= self.hold && lag - self.hold <= TAPS / 2;
        if covered {
            return;
        }
        eprintln!(
            "tutor-stt: the room's delay is {lag} samples; the echo canceller starts again at it"
        );
        self.hold = lag.saturating_sub(LEAD);
        // The line holds what the filter has still to see: the `hold`
        // samples before the block just taken (whose own samples are added
        // after this).
        let len = self.ref_hist.len();
        let have = len.saturating_sub(N).min(self.hold);
        self.line = std::iter::repeat_n(0.0, self.hold - have)
            .chain(self.ref_hist.range(len - N - have..len - N).copied())
            .collect();
        self.ec = EchoCanceller::default();
        self.trained = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests_support::*;
    use super::*;

    /// Blocks of 100 ms through the live canceller, as a microphone gives
    /// them; the room's delay (200 ms) is beyond the taps, so it must be
    /// found on the stream.
    fn run(live: &mut LiveEcho, mic: &[f32], reference: &[f32]) -> Vec<f32> {
        let mut out = vec![];
        for (m, r) in mic.chunks(1_600).zip(reference.chunks(1_600)) {
            out.extend(live.push(m, r));
        }
        out
    }

    #[test]
    fn the_live_canceller_finds_the_room_and_keeps_the_user() {
        let n = 16_000 * 6;
        let tutor = voice(7, n);
        let user = voice(99, n);
        let delay = 3_200;
        let echo = room(&tutor, delay, 1.0, n);
        // The user talks over the tutor from the fourth second on.
        let mic: Vec<f32> = (0..n)
            .map(|i| echo[i] + if i >= 48_000 { user[i] } else { 0.0 })
            .collect();
        let mut live = LiveEcho::default();
        let out = run(&mut live, &mic, &tutor);
        let found = live.delay().expect("the delay is found");
        assert!((found as i64 - delay as i64).abs() <= 4, "{found}");
        // Out one block late.
        let at = |i: usize| out[i + N];
        let alone = 32_000..48_000 - N;
        let left: Vec<f32> = alone.clone().map(at).collect();
        let erle = 10.0 * (mean_square(&mic[alone]) / mean_square(&left).max(1e-12)).log10();
        eprintln!("live: echo alone {erle:.1} dB down (delay {found})");
        assert!(erle > 15.0, "echo only {erle:.1} dB down");
        let talk = 48_000..n - N;
        let residue: Vec<f32> = talk.clone().map(|i| at(i) - user[i]).collect();
        let sir = 10.0 * (energy(&user[talk]) / energy(&residue).max(1e-12)).log10();
        eprintln!("live double talk: the user {sir:.1} dB above the echo left");
        assert!(sir > 10.0, "user's voice only {sir:.1} dB above the rest");
        // A second listen (the microphone reopened) keeps the room.
        live.reopen();
        let again = run(&mut live, &mic[..32_000], &tutor[..32_000]);
        let left: Vec<f32> = (8_000..32_000 - N).map(|i| again[i + N]).collect();
        let erle2 =
            10.0 * (mean_square(&mic[8_000..32_000 - N]) / mean_square(&left).max(1e-12)).log10();
        eprintln!("after reopening: {erle2:.1} dB down from the start");
        assert!(erle2 > 15.0, "the room was forgotten: {erle2:.1} dB");
    }

    #[test]
    fn the_voice_is_queued_cut_and_read_back_by_time() {
        let mut t = VoiceTrack::default();
        let t0 = Instant::now();
        t.played(t0, vec![1.0; 1_600]);
        // Sent while the first still plays: it follows it.
        t.played(t0 + Duration::from_millis(50), vec![2.0; 1_600]);
        let s = t.span(t0 + Duration::from_millis(200), 3_200);
        assert_eq!(s[0], 1.0);
        assert_eq!(s[1_599], 1.0);
        assert_eq!(s[1_600], 2.0);
        t.silenced(t0 + Duration::from_millis(150));
        let s = t.span(t0 + Duration::from_millis(200), 3_200);
        assert_eq!(s[2_000], 2.0);
        assert_eq!(s[2_500], 0.0);
    }
}

//! Synthetic keypoint frames (a fake camera for scripts and tests): a stick
//! figure posed at a pose's target angles, with seeded noise and chosen joint
//! errors, so the real scoring path runs on frames that should pass or fail.

use super::angles::*;
use super::coach::Frame;
use super::pose::PoseSpec;
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthSpec {
    /// Pose to imitate; defaults to the pose being shown.
    pub pose: Option<String>,
    pub seconds: f64,
    #[serde(default = "default_fps")]
    pub fps: f64,
    /// Degrees added to joints' angles, e.g. `{"left_knee": 50}`.
    #[serde(default)]
    pub errors: BTreeMap<String, f64>,
    /// When the errors disappear (the user followed the correction); never if absent.
    pub fix_after_s: Option<f64>,
    /// Keypoints made invisible (score 0), by COCO name, until `fix_after_s`.
    #[serde(default)]
    pub hidden: Vec<String>,
    #[serde(default = "default_noise")]
    pub noise_deg: f64,
    #[serde(default)]
    pub seed: u64,
}

/// Longest synthetic clip, in seconds (24 h). A pose attempt ends at the
/// trainer's time limit (a minute by default), so a longer clip only
/// generates frames nobody scores; 1e12 s asked for terabytes at once.
pub const MAX_SYNTH_SECONDS: f64 = 24.0 * 3600.0;
/// Highest synthetic frame rate. Cameras give 30 to 60 frames a second; the
/// figure does not move faster than the trainer smooths.
pub const MAX_SYNTH_FPS: f64 = 120.0;
/// Most frames one clip may hold (about 420 bytes each, so ~85 MB): the
/// whole 24 h cap at the default 2 fps fits, a day at 120 fps does not.
pub const MAX_SYNTH_FRAMES: usize = 200_000;

/// A synthetic clip setting out of range, named by its field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("synth.{field} = {value}: {message}")]
pub struct SynthError {
    pub field: &'static str,
    pub value: String,
    pub message: String,
}

fn bad(field: &'static str, value: impl std::fmt::Display, message: String) -> SynthError {
    SynthError {
        field,
        value: value.to_string(),
        message,
    }
}

/// `seconds` as a synthetic clip's length: finite, above 0 and at most
/// [`MAX_SYNTH_SECONDS`].
pub fn check_seconds(seconds: f64) -> Result<f64, SynthError> {
    if seconds.is_finite() && seconds > 0.0 && seconds <= MAX_SYNTH_SECONDS {
        Ok(seconds)
    } else {
        Err(bad(
            "seconds",
            seconds,
            format!("a clip lasts a finite number of seconds in (0, {MAX_SYNTH_SECONDS}] (24 h)"),
        ))
    }
}

impl SynthSpec {
    /// Refuses a clip that could not be generated, or only with an
    /// unbounded allocation: its length, rate and frame count, and offsets
    /// that would make the figure's angles NaN.
    pub fn check(&self) -> Result<(), SynthError> {
        check_seconds(self.seconds)?;
        if !(self.fps.is_finite() && self.fps > 0.0 && self.fps <= MAX_SYNTH_FPS) {
            return Err(bad(
                "fps",
                self.fps,
                format!("the rate is a finite number of frames a second in (0, {MAX_SYNTH_FPS}]"),
            ));
        }
        let n = self.frame_count();
        if n > MAX_SYNTH_FRAMES {
            return Err(bad(
                "seconds",
                self.seconds,
                format!(
                    "{n} frames at {} fps; at most {MAX_SYNTH_FRAMES} frames a clip",
                    self.fps
                ),
            ));
        }
        if !(self.noise_deg.is_finite() && self.noise_deg >= 0.0) {
            return Err(bad(
                "noise_deg",
                self.noise_deg,
                "noise is a finite number of degrees, 0 or more".into(),
            ));
        }
        if let Some((_, v)) = self.errors.iter().find(|(_, v)| !v.is_finite()) {
            return Err(bad(
                "errors",
                v,
                "joint errors are finite numbers of degrees".into(),
            ));
        }
        if self.fix_after_s.is_some_and(f64::is_nan) {
            return Err(bad(
                "fix_after_s",
                f64::NAN,
                "a time in seconds, or absent for never".into(),
            ));
        }
        Ok(())
    }

    /// Frames in the clip, both ends included; meaningful once the length
    /// and rate are checked.
    fn frame_count(&self) -> usize {
        (self.seconds * self.fps).round() as usize + 1
    }
}

fn default_fps() -> f64 {
    2.0
}
fn default_noise() -> f64 {
    3.0
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        // xorshift64*: enough for noise, and identical on every platform.
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Frames from `t0` on, one every 1/fps seconds, collected. The clip is
/// checked first ([`SynthSpec::check`]), so the vector is bounded by
/// [`MAX_SYNTH_FRAMES`].
pub fn frames(pose: &PoseSpec, spec: &SynthSpec, t0: f64) -> Result<Vec<Frame>, SynthError> {
    Ok(frames_iter(pose, spec, t0)?.collect())
}

/// The same frames made one at a time, for a caller that may stop early
/// (a pose attempt ends at its time limit).
pub fn frames_iter<'a>(
    pose: &'a PoseSpec,
    spec: &'a SynthSpec,
    t0: f64,
) -> Result<impl Iterator<Item = Frame> + 'a, SynthError> {
    for k in spec.errors.keys() {
        if Joint::from_name(k).is_none() {
            return Err(bad("errors", k, "not a joint".into()));
        }
    }
    for k in &spec.hidden {
        if !KEYPOINT_NAMES.contains(&k.as_str()) {
            return Err(bad("hidden", k, "not a COCO keypoint".into()));
        }
    }
    spec.check()?;
    let mut rng = Rng(spec
        .seed
        .wrapping_mul(2654435761)
        .wrapping_add(0x9E37_79B9_7F4A_7C15)
        | 1);
    let hidden: Vec<usize> = spec
        .hidden
        .iter()
        .map(|h| {
            KEYPOINT_NAMES
                .iter()
                .position(|n| n == h)
                .expect("checked above")
        })
        .collect();
    Ok((0..spec.frame_count()).map(move |i| {
        let dt = i as f64 / spec.fps;
        let broken = spec.fix_after_s.is_none_or(|f| dt < f);
        let angle = |j: Joint, rng: &mut Rng| {
            let mut a =
                pose.target(j).unwrap_or_else(|| rest_angle(j)) + rng.next() * spec.noise_deg;
            if broken {
                a += spec.errors.get(j.name()).copied().unwrap_or(0.0);
            }
            a
        };
        let mut kp = figure(|j| angle(j, &mut rng));
        if broken {
            for &idx in &hidden {
                kp[idx].score = 0.0;
            }
        }
        Frame {
            t: t0 + dt,
            keypoints: kp,
        }
    }))
}

/// Where the figure holds a joint its pose does not score (the paper's poses
/// without a `neck`): head up, shoulders level, arms down, legs straight.
/// Nothing scores it, so any angle would do; a person's at rest keeps the
/// figure a plausible body for whatever else looks at the frames.
fn rest_angle(j: Joint) -> f64 {
    match j {
        Joint::LeftShoulder => 0.0,
        Joint::RightShoulder => 180.0,
        _ => 90.0,
    }
}

/// A stick figure whose segments have the given angles.
fn figure(mut angle: impl FnMut(Joint) -> f64) -> [Keypoint; 17] {
    const L: f64 = 60.0;
    let at = |x: f64, y: f64| Keypoint { x, y, score: 0.9 };
    // Image y grows downwards; angles are y-up.
    let step = |from: Keypoint, a: f64, len: f64| {
        let d = direction(a);
        at(from.x + len * d.x, from.y - len * d.y)
    };
    let back = |to: Keypoint, a: f64, len: f64| {
        let d = direction(a);
        at(to.x - len * d.x, to.y + len * d.y)
    };
    let neck = at(320.0, 160.0);
    let mut kp = [at(0.0, 0.0); 17];
    let ls = step(neck, angle(Joint::LeftShoulder), 40.0);
    let rs = step(neck, angle(Joint::RightShoulder), 40.0);
    // The neck point is the shoulders' midpoint: start the head there.
    let mid = at((ls.x + rs.x) / 2.0, (ls.y + rs.y) / 2.0);
    let nose = step(mid, angle(Joint::Neck), 45.0);
    kp[NOSE] = nose;
    kp[1] = at(nose.x + 6.0, nose.y - 5.0);
    kp[2] = at(nose.x - 6.0, nose.y - 5.0);
    kp[3] = at(nose.x + 12.0, nose.y);
    kp[4] = at(nose.x - 12.0, nose.y);
    kp[L_SHOULDER] = ls;
    kp[R_SHOULDER] = rs;
    kp[L_ELBOW] = back(ls, angle(Joint::LeftElbow), L);
    kp[R_ELBOW] = back(rs, angle(Joint::RightElbow), L);
    kp[L_WRIST] = back(kp[L_ELBOW], angle(Joint::LeftWrist), L);
    kp[R_WRIST] = back(kp[R_ELBOW], angle(Joint::RightWrist), L);
    kp[L_HIP] = at(mid.x + 20.0, mid.y + 150.0);
    kp[R_HIP] = at(mid.x - 20.0, mid.y + 150.0);
    kp[L_KNEE] = back(kp[L_HIP], angle(Joint::LeftKnee), 70.0);
    kp[R_KNEE] = back(kp[R_HIP], angle(Joint::RightKnee), 70.0);
    kp[15] = at(kp[L_KNEE].x, kp[L_KNEE].y + 70.0);
    kp[16] = at(kp[R_KNEE].x, kp[R_KNEE].y + 70.0);
    kp
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trainer::PoseLibrary;

    fn spec(json: &str) -> SynthSpec {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn clip_lengths_and_rates_are_bounded_before_anything_is_allocated() {
        let lib = PoseLibrary::embedded();
        let pose = lib.get("tree").unwrap();
        for (json, field) in [
            (r#"{"seconds": 1e12}"#, "seconds"),
            (r#"{"seconds": 86401}"#, "seconds"),
            (r#"{"seconds": 0}"#, "seconds"),
            (r#"{"seconds": -1}"#, "seconds"),
            (r#"{"seconds": 10, "fps": 1e9}"#, "fps"),
            (r#"{"seconds": 10, "fps": 0}"#, "fps"),
            (r#"{"seconds": 86400, "fps": 100}"#, "seconds"),
            (r#"{"seconds": 10, "noise_deg": -1}"#, "noise_deg"),
        ] {
            let e = frames(pose, &spec(json), 0.0).unwrap_err();
            assert_eq!(e.field, field, "{json}: {e}");
        }
        let e = frames(pose, &spec(r#"{"seconds": 1e12}"#), 0.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("synth.seconds = 1000000000000") && e.contains("86400"),
            "{e}"
        );
        assert!(check_seconds(f64::NAN).is_err() && check_seconds(f64::INFINITY).is_err());
        assert_eq!(check_seconds(MAX_SYNTH_SECONDS), Ok(MAX_SYNTH_SECONDS));
        // A whole day at the default rate is within the frame cap, and lazily
        // only what is taken is made.
        let day = spec(r#"{"seconds": 86400}"#);
        assert!(day.frame_count() <= MAX_SYNTH_FRAMES);
        let first: Vec<Frame> = frames_iter(pose, &day, 5.0).unwrap().take(3).collect();
        assert_eq!(first.len(), 3);
        assert_eq!(first[2].t, 6.0);
        assert_eq!(
            frames(pose, &spec(r#"{"seconds": 3}"#), 0.0).unwrap().len(),
            7
        );
    }
}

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

/// Frames from `t0` on, one every 1/fps seconds.
pub fn frames(pose: &PoseSpec, spec: &SynthSpec, t0: f64) -> Result<Vec<Frame>, String> {
    for k in spec.errors.keys() {
        if Joint::from_name(k).is_none() {
            return Err(format!("errors: {k:?} is not a joint"));
        }
    }
    for k in &spec.hidden {
        if !KEYPOINT_NAMES.contains(&k.as_str()) {
            return Err(format!("hidden: {k:?} is not a COCO keypoint"));
        }
    }
    if spec.fps <= 0.0 || spec.seconds < 0.0 {
        return Err("fps must be positive and seconds not negative".into());
    }
    let mut rng = Rng(spec
        .seed
        .wrapping_mul(2654435761)
        .wrapping_add(0x9E37_79B9_7F4A_7C15)
        | 1);
    let n = (spec.seconds * spec.fps).round() as usize + 1;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let dt = i as f64 / spec.fps;
        let broken = spec.fix_after_s.is_none_or(|f| dt < f);
        let angle = |j: Joint, rng: &mut Rng| {
            let mut a = pose.target(j) + rng.next() * spec.noise_deg;
            if broken {
                a += spec.errors.get(j.name()).copied().unwrap_or(0.0);
            }
            a
        };
        let mut kp = figure(|j| angle(j, &mut rng));
        if broken {
            for h in &spec.hidden {
                let idx = KEYPOINT_NAMES
                    .iter()
                    .position(|n| n == h)
                    .expect("checked above");
                kp[idx].score = 0.0;
            }
        }
        out.push(Frame {
            t: t0 + dt,
            keypoints: kp,
        });
    }
    Ok(out)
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

//! Segment angles from the 17 COCO keypoints.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// COCO keypoint order, as pose estimators emit it.
pub const KEYPOINT_NAMES: [&str; 17] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

pub const NOSE: usize = 0;
pub const L_SHOULDER: usize = 5;
pub const R_SHOULDER: usize = 6;
pub const L_ELBOW: usize = 7;
pub const R_ELBOW: usize = 8;
pub const L_WRIST: usize = 9;
pub const R_WRIST: usize = 10;
pub const L_HIP: usize = 11;
pub const R_HIP: usize = 12;
pub const L_KNEE: usize = 13;
pub const R_KNEE: usize = 14;

/// One keypoint in pixels with the detector's confidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Keypoint {
    pub x: f64,
    pub y: f64,
    pub score: f64,
}

/// The nine scored segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Joint {
    Neck,
    LeftShoulder,
    RightShoulder,
    LeftElbow,
    RightElbow,
    LeftWrist,
    RightWrist,
    LeftKnee,
    RightKnee,
}

impl Joint {
    pub const ALL: [Joint; 9] = [
        Joint::Neck,
        Joint::LeftShoulder,
        Joint::RightShoulder,
        Joint::LeftElbow,
        Joint::RightElbow,
        Joint::LeftWrist,
        Joint::RightWrist,
        Joint::LeftKnee,
        Joint::RightKnee,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Joint::Neck => "neck",
            Joint::LeftShoulder => "left_shoulder",
            Joint::RightShoulder => "right_shoulder",
            Joint::LeftElbow => "left_elbow",
            Joint::RightElbow => "right_elbow",
            Joint::LeftWrist => "left_wrist",
            Joint::RightWrist => "right_wrist",
            Joint::LeftKnee => "left_knee",
            Joint::RightKnee => "right_knee",
        }
    }

    pub fn from_name(s: &str) -> Option<Joint> {
        Joint::ALL.into_iter().find(|j| j.name() == s)
    }

    pub fn index(self) -> usize {
        Joint::ALL
            .iter()
            .position(|j| *j == self)
            .expect("joint in ALL")
    }
}

/// Where a segment starts and ends. `None` as a start means the neck point
/// (the shoulders' midpoint), which no detector outputs.
fn segment(j: Joint) -> (Option<usize>, usize) {
    match j {
        Joint::Neck => (None, NOSE),
        Joint::LeftShoulder => (None, L_SHOULDER),
        Joint::RightShoulder => (None, R_SHOULDER),
        Joint::LeftElbow => (Some(L_ELBOW), L_SHOULDER),
        Joint::RightElbow => (Some(R_ELBOW), R_SHOULDER),
        Joint::LeftWrist => (Some(L_WRIST), L_ELBOW),
        Joint::RightWrist => (Some(R_WRIST), R_ELBOW),
        Joint::LeftKnee => (Some(L_KNEE), L_HIP),
        Joint::RightKnee => (Some(R_KNEE), R_HIP),
    }
}

/// Segment direction as a unit vector in a y-up frame, or `None` when a point
/// is below `min_score` (not visible) or the segment has no length.
pub fn segment_direction(kp: &[Keypoint; 17], j: Joint, min_score: f64) -> Option<Vector2<f64>> {
    let (from, to) = segment(j);
    let p = |i: usize| (kp[i].score >= min_score).then(|| Vector2::new(kp[i].x, kp[i].y));
    let start = match from {
        Some(i) => p(i)?,
        None => (p(L_SHOULDER)? + p(R_SHOULDER)?) / 2.0,
    };
    let d = p(to)? - start;
    let v = Vector2::new(d.x, -d.y);
    let n = v.norm();
    (n > 1e-9).then(|| v / n)
}

/// Angle of a direction against the image x axis, degrees in (-180, 180].
pub fn angle_deg(v: &Vector2<f64>) -> f64 {
    v.y.atan2(v.x).to_degrees()
}

/// Unit direction for an angle in degrees.
pub fn direction(angle_deg: f64) -> Vector2<f64> {
    let r = angle_deg.to_radians();
    Vector2::new(r.cos(), r.sin())
}

/// The true angular difference, in [0, 180]: 179° and -179° are 2° apart.
pub fn angular_difference(a_deg: f64, b_deg: f64) -> f64 {
    let d = (a_deg - b_deg).rem_euclid(360.0);
    if d > 180.0 {
        360.0 - d
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn difference_wraps_around() {
        assert!((angular_difference(179.0, -179.0) - 2.0).abs() < 1e-9);
        assert!((angular_difference(-90.0, 90.0) - 180.0).abs() < 1e-9);
        assert!((angular_difference(10.0, 350.0) - 20.0).abs() < 1e-9);
        assert_eq!(angular_difference(45.0, 45.0), 0.0);
    }

    #[test]
    fn segment_angles_follow_the_image() {
        let mut kp = [Keypoint {
            x: 0.0,
            y: 0.0,
            score: 1.0,
        }; 17];
        kp[L_SHOULDER] = Keypoint {
            x: 110.0,
            y: 100.0,
            score: 1.0,
        };
        kp[R_SHOULDER] = Keypoint {
            x: 90.0,
            y: 100.0,
            score: 1.0,
        };
        kp[NOSE] = Keypoint {
            x: 100.0,
            y: 80.0,
            score: 1.0,
        }; // above the neck: image y is down
        let neck = angle_deg(&segment_direction(&kp, Joint::Neck, 0.3).unwrap());
        assert!((neck - 90.0).abs() < 1e-9);
        let ls = angle_deg(&segment_direction(&kp, Joint::LeftShoulder, 0.3).unwrap());
        assert!(ls.abs() < 1e-9);
        kp[NOSE].score = 0.1;
        assert!(segment_direction(&kp, Joint::Neck, 0.3).is_none());
    }
}

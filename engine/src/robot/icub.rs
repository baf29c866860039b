//! iCub's body as ctpService sees it: the parts, their joints in order, and
//! the joint limits (degrees, from the iCub manual), so a pose file cannot
//! ask the robot for an angle it would refuse or hurt itself reaching.

use super::PartMove;

/// (part, joint names in order, limits). Arms list the 7 arm joints of their
/// 16 (the hand's are left where they are).
/// A joint: its name and its limits in degrees.
pub type JointLimit = (&'static str, f64, f64);

pub const PARTS: &[(&str, &[JointLimit])] = &[
    (
        "head",
        &[
            ("neck_pitch", -40.0, 30.0),
            ("neck_roll", -70.0, 60.0),
            ("neck_yaw", -55.0, 55.0),
            ("eyes_tilt", -35.0, 15.0),
            ("eyes_version", -50.0, 50.0),
            ("eyes_vergence", 0.0, 90.0),
        ],
    ),
    (
        "torso",
        &[
            ("yaw", -50.0, 50.0),
            ("roll", -30.0, 30.0),
            ("pitch", -10.0, 70.0),
        ],
    ),
    ("left_arm", ARM),
    ("right_arm", ARM),
    ("left_leg", LEG),
    ("right_leg", LEG),
];

const ARM: &[JointLimit] = &[
    ("shoulder_pitch", -95.0, 10.0),
    ("shoulder_roll", 0.0, 160.0),
    ("shoulder_yaw", -37.0, 80.0),
    ("elbow", 15.0, 106.0),
    ("wrist_prosup", -60.0, 60.0),
    ("wrist_pitch", -80.0, 25.0),
    ("wrist_yaw", -20.0, 25.0),
];

const LEG: &[JointLimit] = &[
    ("hip_pitch", -44.0, 132.0),
    ("hip_roll", -17.0, 119.0),
    ("hip_yaw", -79.0, 79.0),
    ("knee", -125.0, 23.0),
    ("ankle_pitch", -42.0, 21.0),
    ("ankle_roll", -24.0, 24.0),
];

/// Joint targets for `part`, checked against the limits.
pub fn check(part: &str, positions: &[f64]) -> Result<(), String> {
    let Some((_, joints)) = PARTS.iter().find(|(p, _)| *p == part) else {
        let known: Vec<&str> = PARTS.iter().map(|(p, _)| *p).collect();
        return Err(format!(
            "{part:?} is not an iCub part; parts: {}",
            known.join(", ")
        ));
    };
    if positions.is_empty() || positions.len() > joints.len() {
        return Err(format!(
            "{part} takes 1 to {} joint targets, got {}",
            joints.len(),
            positions.len()
        ));
    }
    for (v, (name, lo, hi)) in positions.iter().zip(joints.iter()) {
        if !(lo..=hi).contains(&v) {
            return Err(format!(
                "{part}.{name} = {v} is outside its limits {lo}..{hi}"
            ));
        }
    }
    Ok(())
}

/// The home posture: standing, arms relaxed at the sides, looking ahead.
pub fn home(time_s: f64) -> Vec<PartMove> {
    let m = |part: &str, positions: &[f64]| PartMove {
        part: part.into(),
        time_s,
        positions: positions.to_vec(),
    };
    vec![
        m("torso", &[0.0, 0.0, 0.0]),
        m("left_arm", &[-25.0, 20.0, 0.0, 50.0, 0.0, 0.0, 0.0]),
        m("right_arm", &[-25.0, 20.0, 0.0, 50.0, 0.0, 0.0, 0.0]),
        m("left_leg", &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        m("right_leg", &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ]
}

#[cfg(test)]
mod tests {
    #[test]
    fn limits_are_checked_per_joint() {
        assert!(super::check("left_arm", &[-90.0, 20.0, 0.0, 60.0]).is_ok());
        assert_eq!(
            super::check("left_arm", &[-90.0, 20.0, 0.0, 160.0]).unwrap_err(),
            "left_arm.elbow = 160 is outside its limits 15..106"
        );
        assert!(super::check("tail", &[1.0])
            .unwrap_err()
            .contains("not an iCub part"));
        assert!(super::check("torso", &[0.0; 4]).is_err());
        for (_, m) in super::home(2.0).iter().map(|m| (0, m)) {
            super::check(&m.part, &m.positions).unwrap();
        }
    }
}

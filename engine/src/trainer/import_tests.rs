//! The paper's library into pose files: on our own fixture library in the
//! paper's layout (`tests/fixtures/paper_poses`), and on single files made
//! here to break one rule each.

use super::*;
use crate::trainer::{synth, Coach, PoseLibrary, TrainerConfig};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/paper_poses")
}

/// A file with every segment but `neck`, each corrected in both languages,
/// with `edit` applied to its JSON first.
fn file(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = serde_json::json!({
        "value": {}, "ins": {"english": {}, "italian": {}},
        "critical_joints": {"left_knee": ["ginocchio piegato"]},
        "show_correction": {"left_knee": ["prova_legL"]}
    });
    for j in Joint::ALL.iter().skip(1) {
        v["value"][j.name()] = 45.0.into();
        v["ins"]["english"][j.name()] = serde_json::json!([format!("Fix your {}.", j.name())]);
        v["ins"]["italian"][j.name()] = serde_json::json!([format!("Sistema {}.", j.name())]);
    }
    edit(&mut v);
    v.to_string()
}

fn draft(text: &str) -> Result<Draft, ImportError> {
    let mut w = Vec::new();
    Draft::read(
        Path::new("lib/level_2/prova_pose.JSON"),
        text,
        2,
        "prova",
        Some("test"),
        Angles::Paper,
        &mut w,
    )
}

#[test]
fn the_fixture_library_imports_by_level_with_italian_names_and_english_aliases() {
    let imp = import_dir(&fixture(), &ImportOptions::default()).unwrap();
    let got: Vec<(u8, u8, &str, Vec<&str>)> = imp
        .poses
        .iter()
        .map(|p| {
            let s = &p.spec;
            (
                s.level,
                s.order,
                s.name.as_str(),
                s.aliases.iter().map(String::as_str).collect(),
            )
        })
        .collect();
    assert_eq!(
        got,
        [
            (1, 1, "aeroplano", vec!["airplane"]),
            (1, 2, "granchio", vec!["crab"]),
            (1, 3, "guerriero", vec!["warrior"]),
            (2, 1, "albero", vec!["tree"]),
            (2, 2, "fenicottero", vec!["flamingo"]),
            (2, 3, "lottatore", vec!["wrestler"]),
            // The same word in both languages is no alias.
            (3, 1, "cactus", vec![]),
            (3, 2, "ruota", vec!["wheel"]),
            (3, 3, "triangolo", vec!["triangle"]),
        ]
    );
    let pose = |n: &str| &imp.poses.iter().find(|p| p.spec.name == n).unwrap().spec;
    // Two files have no neck: it is not scored, the rest is.
    for n in ["granchio", "ruota"] {
        assert_eq!(pose(n).target(Joint::Neck), None, "{n}");
        assert_eq!(pose(n).scored().len(), 8, "{n}");
    }
    assert_eq!(
        imp.poses
            .iter()
            .filter(|p| p.spec.target(Joint::Neck).is_some())
            .count(),
        7
    );
    // More digits than a double holds: the nearest double.
    assert_eq!(pose("ruota").target(Joint::LeftKnee), Some(-40.0));
    assert_eq!(pose("aeroplano").target(Joint::RightKnee), Some(128.5));
    let a = pose("aeroplano");
    assert_eq!(a.key(), [Joint::LeftElbow, Joint::RightElbow]);
    assert_eq!(a.critical_joints["left_elbow"], ["braccio sinistro teso"]);
    assert_eq!(
        a.gestures(Joint::RightKnee),
        ["aeroplano_legR", "rest_position"]
    );
    assert_eq!(a.gestures(Joint::Neck), [] as [String; 0]);
    assert_eq!(
        a.icub.as_ref().unwrap().sequence.as_deref(),
        Some("aeroplano")
    );
    assert!(a.icub.as_ref().unwrap().moves().is_empty());
    assert_eq!(a.display.en, "airplane pose");
    assert_eq!(a.display.it, "posizione dell'aeroplano");
    assert_eq!(a.instruction.en, "Copy my airplane pose and hold it still.");
    // The first sentence is spoken, the second kept as a comment.
    assert_eq!(
        a.corrections["neck"].en,
        "Keep your head up and look straight ahead."
    );
    let toml = &imp.poses[0].toml;
    assert!(
        toml.contains("# also in the file (en), not spoken: Lift your chin a little."),
        "{toml}"
    );
    // The file's angles are the paper's: mirrored into tutor's, and kept.
    assert_eq!(a.target(Joint::LeftShoulder), Some(2.5));
    assert!(
        toml.contains("left_shoulder = 2.5  # the file's 177.5\n"),
        "{toml}"
    );
    assert!(toml.contains("neck = 90\n"), "{toml}");
    assert_eq!(
        imp.poses[0].source,
        Path::new("level_1/aeroplano_pose.JSON")
    );
    assert_eq!(imp.poses[0].file_name, "aeroplano.toml");
    // What was left out is said, naming the file.
    let w = imp.warnings.join("\n");
    assert!(
        w.contains("granchio_pose.JSON: ins.neck left out: value.neck is missing"),
        "{w}"
    );
    assert!(w.contains("README.md: not a level folder, left out"), "{w}");
}

#[test]
fn written_pose_files_load_as_a_library_that_finds_english_names() {
    let imp = import_dir(&fixture(), &ImportOptions::default()).unwrap();
    let dir = tempfile::TempDir::new().unwrap();
    for p in &imp.poses {
        std::fs::write(dir.path().join(&p.file_name), &p.toml).unwrap();
    }
    let lib = PoseLibrary::load(dir.path()).unwrap();
    assert_eq!(lib.get("Airplane").unwrap().name, "aeroplano");
    assert_eq!(lib.get("triangle").unwrap().level, 3);
    let names: Vec<&str> = lib.level(1).iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["aeroplano", "granchio", "guerriero"]);
}

#[test]
fn a_pose_without_a_neck_is_scored_without_it_and_can_be_held() {
    let imp = import_dir(&fixture(), &ImportOptions::default()).unwrap();
    let spec = imp
        .poses
        .iter()
        .find(|p| p.spec.name == "granchio")
        .unwrap()
        .spec
        .clone();
    let clip: synth::SynthSpec = serde_json::from_str(r#"{"seconds": 14, "fps": 2}"#).unwrap();
    let mut coach = Coach::new(
        spec.clone(),
        TrainerConfig::default(),
        crate::lang::Lang::En,
    );
    let mut done = false;
    for f in synth::frames(&spec, &clip, 0.0).unwrap() {
        let s = coach.observe(&f);
        assert_eq!(
            s.errors[Joint::Neck.index()],
            None,
            "the neck is never scored"
        );
        assert!(s.errors[Joint::LeftKnee.index()].is_some());
        done |= s.done;
    }
    assert!(done, "held for 10 s");
}

#[test]
fn a_target_out_of_range_is_refused_naming_the_file_the_segment_and_the_range() {
    for bad in [180.5, -181.0, 1e300] {
        let text = file(|v| v["value"]["left_knee"] = bad.into());
        let e = draft(&text).unwrap_err().to_string();
        assert!(
            e.contains("lib/level_2/prova_pose.JSON")
                && e.contains("value.left_knee")
                && e.contains("within -180..=180"),
            "{bad}: {e}"
        );
    }
    let e = draft(&file(|v| v["value"]["left_knee"] = "ninety".into()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("value.left_knee: \"ninety\" is not a number"),
        "{e}"
    );
    // Past a double's range is not JSON we can read: named as such.
    let e = draft(r#"{"value": {"neck": 1e400}}"#)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("lib/level_2/prova_pose.JSON: not JSON"),
        "{e}"
    );
    let e = draft(&file(|v| v["value"]["left_hand"] = 10.0.into()))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("value.left_hand: \"left_hand\" is not a segment; segments: neck"),
        "{e}"
    );
}

#[test]
fn a_missing_neck_is_not_scored_and_its_other_fields_are_left_out() {
    let mut w = Vec::new();
    let text = file(|v| {
        v["ins"]["english"]["neck"] = serde_json::json!(["Head up."]);
        v["show_correction"]["neck"] = serde_json::json!(["prova_head"]);
    });
    let d = Draft::read(
        Path::new("p.JSON"),
        &text,
        2,
        "prova",
        None,
        Angles::Paper,
        &mut w,
    )
    .unwrap();
    assert!(!d.targets.contains_key(&Joint::Neck));
    assert!(!d.gestures.contains_key(&Joint::Neck));
    let w = w.join("\n");
    assert!(
        w.contains("ins.neck left out") && w.contains("show_correction.neck left out"),
        "{w}"
    );
    let p = d
        .finish(Path::new("p.JSON"), Path::new("level_2/p.JSON"), 1)
        .unwrap();
    assert!(
        p.toml.contains("# Not in the file, so not scored: neck."),
        "{}",
        p.toml
    );
    assert!(p.spec.aliases.is_empty());
    assert_eq!(p.spec.display.en, "prova pose");
    assert_eq!(p.spec.display.it, "posizione prova");
    // A critical joint must be scored: that is a contradiction, refused.
    let e = draft(&file(|v| {
        v["critical_joints"]["neck"] = serde_json::json!(["testa"])
    }))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("critical_joints.neck: names a segment with no target"),
        "{e}"
    );
}

#[test]
fn a_correction_in_one_language_only_is_refused_naming_the_segment() {
    let e = draft(&file(|v| {
        v["ins"]["italian"]
            .as_object_mut()
            .unwrap()
            .remove("left_wrist");
    }))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains(
            "prova_pose.JSON: ins.italian.left_wrist: missing, but ins.english.left_wrist has one"
        ),
        "{e}"
    );
    let e = draft(&file(|v| {
        v["ins"]["english"]["right_knee"] = serde_json::json!(["  "])
    }))
    .unwrap_err()
    .to_string();
    assert!(e.contains("ins.english.right_knee: missing"), "{e}");
    let e = draft(&file(|v| {
        v["show_correction"]["left_knee"] = serde_json::json!(["two words"])
    }))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("show_correction.left_knee[0]") && e.contains("not a motion sequence name"),
        "{e}"
    );
    let e = draft(&file(|v| {
        v.as_object_mut().unwrap().remove("ins");
    }))
    .unwrap_err()
    .to_string();
    assert!(e.contains(": ins: is missing"), "{e}");
}

#[test]
fn folder_and_file_names_give_the_level_and_the_name() {
    assert_eq!(level_of("level_1"), Ok(1));
    assert_eq!(level_of("Level_3"), Ok(3));
    for bad in [
        "level_0", "level_4", "level_01", "level_x", "levels", "poses", "lv",
    ] {
        let e = level_of(bad).unwrap_err();
        assert!(e.contains("level_1, level_2 and level_3"), "{bad}: {e}");
    }
    assert_eq!(
        pose_name("aeroplano_pose.JSON"),
        Ok(Some("aeroplano".into()))
    );
    assert_eq!(pose_name("Ruota_Pose.json"), Ok(Some("ruota".into())));
    assert_eq!(pose_name("notes.json"), Ok(None));
    assert_eq!(pose_name("albero_pose.toml"), Ok(None));
    assert_eq!(pose_name("README"), Ok(None));
    assert!(pose_name("_pose.json").is_err());
    assert!(pose_name("mezza luna_pose.json")
        .unwrap_err()
        .contains("\"mezza luna\""));
    assert!(pose_name("però_pose.json").is_err());
}

#[test]
fn a_bad_folder_is_refused_and_nothing_is_returned() {
    let lib = tempfile::TempDir::new().unwrap();
    let l1 = lib.path().join("level_1");
    std::fs::create_dir(&l1).unwrap();
    std::fs::write(l1.join("prova_pose.JSON"), file(|_| {})).unwrap();
    std::fs::create_dir(lib.path().join("level_4")).unwrap();
    let e = import_dir(lib.path(), &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("level_4") && e.contains("not a level folder"),
        "{e}"
    );
    std::fs::remove_dir(lib.path().join("level_4")).unwrap();
    // An unknown pose: no English alias unless one is given, and a warning.
    let imp = import_dir(lib.path(), &ImportOptions::default()).unwrap();
    assert!(imp.poses[0].spec.aliases.is_empty());
    assert!(
        imp.warnings
            .iter()
            .any(|w| w.contains("--alias prova=ENGLISH")),
        "{:?}",
        imp.warnings
    );
    let opts = ImportOptions {
        english: [("prova".to_string(), "Trial".to_string())].into(),
        ..Default::default()
    };
    let imp = import_dir(lib.path(), &opts).unwrap();
    assert_eq!(imp.poses[0].spec.aliases, ["trial"]);
    assert_eq!(imp.poses[0].spec.display.en, "trial pose");
    assert!(imp.warnings.is_empty(), "{:?}", imp.warnings);
    let opts = ImportOptions {
        english: [("provaa".to_string(), "trial".to_string())].into(),
        ..Default::default()
    };
    let e = import_dir(lib.path(), &opts).unwrap_err().to_string();
    assert!(e.contains("no such pose; poses: prova"), "{e}");
    // No level folders at all.
    let empty = tempfile::TempDir::new().unwrap();
    let e = import_dir(empty.path(), &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("no level_1, level_2 or level_3 folder"), "{e}");
    // The same name in two levels.
    let l2 = lib.path().join("level_2");
    std::fs::create_dir(&l2).unwrap();
    std::fs::write(l2.join("Prova_pose.json"), file(|_| {})).unwrap();
    let e = import_dir(lib.path(), &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pose \"prova\" is also level_1/prova_pose.JSON"),
        "{e}"
    );
}

#[test]
fn text_that_needs_escaping_reads_back_as_written() {
    let tricky = "Say \"up\" \\ then\tbreathe — così.";
    let text =
        file(|v| v["ins"]["english"]["left_knee"] = serde_json::json!([tricky, "two\nlines"]));
    let d = draft(&text).unwrap();
    let p = d
        .finish(Path::new("x"), Path::new("level_2/prova_pose.JSON"), 1)
        .unwrap();
    assert_eq!(p.spec.corrections["left_knee"].en, tricky);
    assert!(p.toml.contains("not spoken: two lines"), "{}", p.toml);
    // Every angle reads back as the same double; -0 is the angle 0.
    let text = file(|v| {
        v["value"]["left_knee"] = serde_json::json!(-0.0);
        v["value"]["right_knee"] = serde_json::json!(0.1 + 0.2);
    });
    let mut w = Vec::new();
    let path = Path::new("x");
    let d = Draft::read(path, &text, 1, "prova", None, Angles::Tutor, &mut w).unwrap();
    let p = d.finish(path, path, 1).unwrap();
    assert_eq!(
        p.spec.target(Joint::LeftKnee).map(f64::to_bits),
        Some(0.0f64.to_bits())
    );
    assert_eq!(p.spec.target(Joint::RightKnee), Some(0.1 + 0.2));
    assert!(!p.toml.contains("  # the file's"), "{}", p.toml);
}

/// The paper's `atan2(y1 - y2, x1 - x2)` on pixels is tutor's angle
/// mirrored about the vertical: a left shoulder out to the image's right is
/// 180 there and 0 here; straight up or down is the same in both.
#[test]
fn the_papers_angles_become_tutors() {
    for (theirs, ours) in [
        (180.0, 0.0),
        (0.0, 180.0),
        (-0.0, 180.0),
        (90.0, 90.0),
        (-90.0, -90.0),
        (-180.0, 0.0),
        (-0.5, -179.5),
        (135.0, 45.0),
        (-45.0, -135.0),
    ] {
        let got = Angles::Paper.to_tutor(theirs);
        assert_eq!(got, ours, "{theirs}");
        assert!(got > -180.0 && got <= 180.0);
    }
    assert_eq!(Angles::Tutor.to_tutor(-0.0).to_bits(), 0.0f64.to_bits());
    // Real segments: the paper's formula on the pixels against tutor's own
    // angle of the same keypoints.
    use crate::trainer::angles::{angle_deg, segment_direction, Keypoint};
    let kp = |x: f64, y: f64| Keypoint { x, y, score: 1.0 };
    let mut k = [kp(0.0, 0.0); 17];
    k[5] = kp(120.0, 100.0); // the left shoulder, on the image's right
    k[6] = kp(80.0, 100.0);
    k[7] = kp(150.0, 70.0); // the left elbow, up and out
    let neck = (100.0, 100.0);
    for (j, p1, p2) in [
        (Joint::LeftShoulder, neck, (120.0, 100.0)),
        (Joint::RightShoulder, neck, (80.0, 100.0)),
        (Joint::LeftElbow, (150.0, 70.0), (120.0, 100.0)),
    ] {
        let (p1, p2): ((f64, f64), (f64, f64)) = (p1, p2);
        let theirs = (p1.1 - p2.1).atan2(p1.0 - p2.0).to_degrees();
        let ours = angle_deg(&segment_direction(&k, j, 0.3).unwrap());
        let got = Angles::Paper.to_tutor(theirs);
        let apart = crate::trainer::angles::angular_difference(got, ours);
        assert!(apart < 1e-9, "{j:?}: theirs {theirs}, ours {ours}");
    }
}

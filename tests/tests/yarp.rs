//! The YARP driver against a real YARP (built by ./setup-yarp.sh) inside a
//! private network namespace: `yarp rpcserver --echo` stands in for iCub's
//! modules and `yarp read` for iSpeak.

mod common;

use common::robot::*;
use common::yarp::*;
use common::*;
use std::time::{Duration, Instant};
use tutor_engine::robot::{
    Action, Backoff, Expression, Gaze, LinkState, RobotDriver, RobotReport, Sent, Supervised,
};
use tutor_engine::SessionEvent;

/// YARP also tries multicast: every YARP process of these tests runs in a
/// network namespace of its own that has only loopback. This test re-runs
/// this binary's `netns_` tests inside one.
#[test]
fn yarp_tests_run_in_a_private_network_namespace() {
    run_netns_tests(4);
}

const PARTS: [&str; 5] = ["torso", "left_arm", "right_arm", "left_leg", "right_leg"];

fn numbers(s: &str) -> Vec<f64> {
    s.split(|c: char| c.is_whitespace() || c == '(' || c == ')')
        .filter_map(|w| w.parse().ok())
        .collect()
}

#[test]
#[ignore = "run inside the network namespace by yarp_tests_run_in_a_private_network_namespace"]
fn netns_a_session_drives_the_icub_ports() {
    let mut y = Yarp::start("session");
    y.echo("/icub/face/emotions/in");
    y.echo("/iKinGazeCtrl/rpc");
    for p in PARTS {
        y.echo(&format!("/ctpservice/{p}/rpc"));
    }
    let speech = y.read("/iSpeak");
    let home = scratch("yarp-session");
    for carrier in ["text", "tcp"] {
        let o = fake_session(
            &home,
            &[
                "--robot",
                "yarp",
                "--speak",
                "robot",
                "--yarp-carrier",
                carrier,
            ],
            &[("YARP_CONFIG_HOME", y.conf.path())],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let ev = events(&o);
        let skipped: Vec<&SessionEvent> = ev
            .iter()
            .filter(|e| {
                matches!(
                    e,
                    SessionEvent::RobotSkipped { .. } | SessionEvent::RobotRefused { .. }
                )
            })
            .collect();
        assert!(skipped.is_empty(), "{carrier}: {skipped:?}");
        let sent: Vec<&Sent> = ev
            .iter()
            .flat_map(|e| match e {
                SessionEvent::Robot {
                    report: RobotReport::Done { sent, .. },
                    ..
                } => sent.as_slice(),
                _ => &[],
            })
            .collect();
        // Every rpc was answered by the echo server with the command itself.
        for s in &sent {
            let Some(r) = s.reply.as_deref() else {
                continue;
            };
            let c = s.command.as_str();
            assert_eq!(numbers(c), numbers(r), "{carrier}: {s:?}");
            assert_eq!(
                c.split_whitespace().next(),
                r.split_whitespace().next(),
                "{carrier}: {s:?}"
            );
        }
        let to = |port: &str| {
            sent.iter()
                .filter(|s| s.target == port)
                .map(|s| s.command.clone())
                .collect::<Vec<_>>()
        };
        assert!(to("/icub/face/emotions/in").contains(&"set all hap".to_string()));
        assert!(to("/iKinGazeCtrl/rpc")
            .iter()
            .any(|c| c.starts_with("look ang (abs") && numbers(c) == [0.0, -25.0, 3.0]));
        // The tree pose, as its file gives it, then the home posture.
        let leg = to("/ctpservice/left_leg/rpc");
        assert!(
            leg.iter().any(|c| c.starts_with("ctpq time 3.0 off 0 pos")
                && numbers(c) == [3.0, 0.0, 35.0, 60.0, 40.0, -110.0, 0.0, 0.0]),
            "{leg:?}"
        );
        assert_eq!(
            to("/ctpservice/torso/rpc").len(),
            4,
            "home, tree, home, home"
        );
    }
    // What iSpeak received, as `yarp read` printed it.
    wait_until("yarp read", Duration::from_secs(5), || {
        std::fs::read_to_string(&speech)
            .unwrap_or_default()
            .matches("Goodbye Ada, see you soon!")
            .count()
            == 2
    });
    let heard = std::fs::read_to_string(&speech).unwrap();
    assert!(heard.contains("\"Let us try the tree pose.\""), "{heard}");
    assert!(
        heard.contains("join your hands above your head."),
        "{heard}"
    );
}

fn yarp_driver() -> Supervised {
    let cfg = tutor_models::robot::yarp::YarpConfig {
        nameserver: "127.0.0.1:10000".into(),
        ..Default::default()
    };
    let t = tutor_models::robot::yarp::YarpTransport::new(cfg).unwrap();
    let fast = Backoff {
        first: Duration::from_millis(100),
        max: Duration::from_millis(400),
        check_every: Duration::from_millis(200),
    };
    Supervised::start("yarp", t.describe(), t, fast)
}

fn flush_until(
    d: &mut Supervised,
    what: &str,
    mut f: impl FnMut(&[RobotReport]) -> bool,
) -> Vec<RobotReport> {
    let mut all = vec![];
    let t0 = Instant::now();
    loop {
        all.extend(d.flush(Duration::from_secs(2)));
        if f(&all) {
            return all;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "timed out waiting for {what}: {all:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
#[ignore = "run inside the network namespace by yarp_tests_run_in_a_private_network_namespace"]
fn netns_the_link_survives_a_name_server_restart() {
    let mut y = Yarp::start("restart");
    y.echo("/icub/face/emotions/in");
    let mut d = yarp_driver();
    d.act(face(Expression::Happy));
    let r = flush_until(&mut d, "the first action", |r| {
        r.iter().any(|r| matches!(r, RobotReport::Done { .. }))
    });
    assert_eq!(d.link(), LinkState::Connected, "{r:?}");
    let ns = tutor_yarp::NameServer::new("127.0.0.1:10000");
    assert!(ns.query("/tutor/face:o").is_ok(), "our port is registered");

    y.kill_server();
    flush_until(&mut d, "the loss to be noticed", |r| {
        r.iter().any(|r| {
            matches!(
                r,
                RobotReport::Link {
                    link: LinkState::Retrying { .. }
                }
            )
        })
    });
    // The session goes on meanwhile: the established connection still works or
    // the action is kept for later; nothing blocks.
    let t0 = Instant::now();
    d.act(face(Expression::Sad));
    assert!(t0.elapsed() < Duration::from_millis(50));

    y.start_server();
    flush_until(&mut d, "the link to come back", |r| {
        r.iter().any(|r| {
            matches!(
                r,
                RobotReport::Link {
                    link: LinkState::Connected
                }
            )
        })
    });
    // Our port is registered again with the new name server.
    assert!(ns.query("/tutor/face:o").is_ok(), "re-registered");
    d.act(face(Expression::Shy));
    let r = flush_until(&mut d, "an action after the restart", |r| {
        r.iter().any(
            |r| matches!(r, RobotReport::Done { action, .. } if *action == face(Expression::Shy)),
        )
    });
    let last = r.iter().rev().find_map(|r| match r {
        RobotReport::Done { sent, .. } => Some(sent[0].clone()),
        _ => None,
    });
    assert_eq!(last.unwrap().reply.as_deref(), Some("set all shy"));
}

#[test]
#[ignore = "run inside the network namespace by yarp_tests_run_in_a_private_network_namespace"]
fn netns_a_lost_port_is_retried_and_the_robot_shows_the_present() {
    let mut y = Yarp::start("lostport");
    y.echo("/icub/face/emotions/in");
    y.echo("/iKinGazeCtrl/rpc");
    let mut d = yarp_driver();
    d.act(face(Expression::Happy));
    flush_until(&mut d, "the first action", |r| {
        r.iter().any(|r| matches!(r, RobotReport::Done { .. }))
    });
    y.kill_peer("/icub/face/emotions/in");
    let ns = tutor_yarp::NameServer::new("127.0.0.1:10000");
    let _ = ns.unregister("/icub/face/emotions/in");
    d.act(face(Expression::Sad));
    d.act(Action::Look { gaze: Gaze::USER });
    d.act(face(Expression::Surprised));
    let r = flush_until(&mut d, "the loss", |r| {
        r.iter().any(|r| {
            matches!(
                r,
                RobotReport::Link {
                    link: LinkState::Retrying { .. }
                }
            )
        })
    });
    assert!(
        r.iter().any(|r| matches!(r, RobotReport::Skipped { .. })),
        "{r:?}"
    );
    // The gaze controller is still there: its action is not held up.
    assert!(
        r.iter().any(|r| matches!(
            r,
            RobotReport::Done {
                action: Action::Look { .. },
                ..
            }
        )),
        "{r:?}"
    );
    // The face module comes back: the newest face is replayed.
    y.echo("/icub/face/emotions/in");
    let r = flush_until(&mut d, "the replay", |r| {
        r.iter().any(|r| matches!(r, RobotReport::Done { action, .. } if *action == face(Expression::Surprised)))
    });
    assert!(
        !r.iter().any(
            |r| matches!(r, RobotReport::Done { action, .. } if *action == face(Expression::Sad))
        ),
        "only the newest face is replayed: {r:?}"
    );
    assert_eq!(d.link(), LinkState::Connected);
}

/// An imported pose shown by its motion sequence and a correction's gesture:
/// both go to the motion player as `play <name>` (README "Robots and voice").
#[test]
#[ignore = "run inside the network namespace by yarp_tests_run_in_a_private_network_namespace"]
fn netns_sequences_and_gestures_go_to_the_motion_player() {
    let mut y = Yarp::start("motion");
    y.echo("/motionPlayer/rpc");
    let mut d = yarp_driver();
    d.act(Action::ShowPose {
        pose: "aeroplano".into(),
        moves: vec![],
        sequence: Some("aeroplano".into()),
    });
    d.act(Action::Gesture {
        name: "aeroplano_armL".into(),
    });
    let r = flush_until(&mut d, "both to be played", |r| {
        r.iter()
            .filter(|r| matches!(r, RobotReport::Done { .. }))
            .count()
            == 2
    });
    let sent: Vec<(String, String, Option<String>)> = r
        .iter()
        .flat_map(|r| match r {
            RobotReport::Done { sent, .. } => sent.clone(),
            _ => vec![],
        })
        .map(|s| (s.target, s.command, s.reply))
        .collect();
    let played = |name: &str| {
        (
            "/motionPlayer/rpc".to_string(),
            format!("play {name}"),
            Some(format!("play {name}")),
        )
    };
    assert_eq!(
        sent,
        [played("aeroplano"), played("aeroplano_armL")],
        "{r:?}"
    );
}

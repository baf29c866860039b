//! Every seam's contract (`tutor_engine::testing::contract`) on its FAKE, and
//! on the engine's own implementations where they need no model. The same
//! suites run on the real adapters in `tests/tests/contracts.rs`.

use std::time::Duration;
use tutor_engine::memory::recall::{FirstOf, Recollection, SummaryRecall};
use tutor_engine::robot::supervisor::{Backoff, Supervised};
use tutor_engine::robot::{Action, Expression, SimRobot};
use tutor_engine::testing::{
    contract, FakeEmbedder, FakeLlm, FakeRecall, FakeSink, FakeSpeech, FakeTransport, FakeVoice,
    Scratch,
};

#[test]
fn fake_llm_keeps_the_language_model_contract() {
    let mut llm = FakeLlm::new(contract::language_model_script());
    contract::language_model(&mut llm);
    assert_eq!(llm.remaining(), 0, "the contract used the whole script");
}

#[test]
fn fake_embedder_keeps_the_embedder_contract() {
    contract::embedder(&mut FakeEmbedder { dim: 64 });
}

#[test]
fn fake_speech_keeps_the_speech_to_text_contract() {
    let dir = Scratch::new("contract-speech");
    let wav = dir.join("hello.wav");
    std::fs::write(&wav, b"a recording").unwrap();
    let said = "Hello, my name is Marco.";
    contract::speech_to_text(&mut FakeSpeech::new([said]), &wav, said);
}

#[test]
fn fake_voice_keeps_the_synthesizer_contract() {
    contract::synthesizer(&mut FakeVoice::new());
}

#[test]
fn fake_sink_keeps_the_audio_sink_contract() {
    let sink = FakeSink::new();
    let heard = sink.clone();
    contract::audio_sink(&mut sink.clone(), &mut || {
        let h = heard.heard();
        (h.audio(), h.rate.unwrap_or(0))
    });
    assert_eq!(sink.heard().utterances, 2);
}

#[test]
fn fake_transport_keeps_the_transport_contract() {
    let mut t = FakeTransport::new();
    let link = t.clone();
    let face = Action::Expression {
        expression: Expression::Happy,
    };
    contract::transport(&mut t, &face, &mut || link.set_up("face", false));
}

#[test]
fn the_supervised_driver_over_the_fake_keeps_the_robot_driver_contract() {
    let fast = Backoff {
        first: Duration::from_millis(20),
        max: Duration::from_millis(50),
        check_every: Duration::from_millis(20),
    };
    let mut d = Supervised::start("fake", "fake link".into(), FakeTransport::new(), fast);
    contract::robot_driver(&mut d);
}

#[test]
fn the_simulator_keeps_the_robot_driver_contract() {
    contract::robot_driver(&mut SimRobot::new());
}

fn marco() -> Recollection {
    Recollection {
        user: "Marco".into(),
        sessions: 2,
        facts: "plays football".into(),
        level: Some(2),
    }
}

#[test]
fn fake_recall_keeps_the_memory_recall_contract() {
    contract::memory_recall(&FakeRecall::new([marco()]), "Marco");
}

#[test]
fn summary_recall_and_first_of_keep_the_memory_recall_contract() {
    let dir = Scratch::new("contract-recall");
    let s = dir.join("marco").join("20260201-100000");
    std::fs::create_dir_all(&s).unwrap();
    std::fs::write(
        s.join("Summary.txt"),
        "# Marco\nPlays football.\nTraining level: 2\n",
    )
    .unwrap();
    contract::memory_recall(&SummaryRecall::new(&dir), "Marco");
    let both = FirstOf(vec![
        Box::new(FakeRecall::default()),
        Box::new(SummaryRecall::new(&dir)),
    ]);
    contract::memory_recall(&both, "Marco");
}

//! Every seam's contract (`tutor_engine::testing::contract`) on the real
//! adapters: llama.cpp on the tiny model, MiniLM, the `tutor-stt` child,
//! Piper and espeak-ng, the WAV sink, the simulator, the summaries on disk,
//! and the YARP transport (and the driver over it) on a real YARP inside a
//! private network namespace. The fakes keep the same contracts in
//! `engine/tests/contracts.rs`. Each suite is a few model calls.

mod common;

use common::yarp::*;
use common::*;
use std::process::Command;
use std::time::Duration;
use tutor_engine::memory::recall::SummaryRecall;
use tutor_engine::perception::stt_child::{SttChild, SttCommand};
use tutor_engine::robot::supervisor::{Backoff, Supervised};
use tutor_engine::robot::{Action, Expression, SimRobot};
use tutor_engine::testing::contract;
use tutor_models::llama::{LlamaConfig, LlamaLm, PromptCache};
use tutor_models::minilm::MiniLm;
use tutor_models::robot::yarp::{YarpConfig, YarpTransport};
use tutor_models::tts::espeak::Espeak;
use tutor_models::tts::piper::Piper;
use tutor_models::tts::wav::{parse_wav, WavSink};

#[test]
fn llama_keeps_the_language_model_contract() {
    let _one = real_model_lock();
    let cfg = LlamaConfig {
        context: 1024,
        ..Default::default()
    };
    let mut llm = LlamaLm::load(&model("smollm2-135m-instruct-q4_1.gguf"), cfg).unwrap();
    contract::language_model(&mut llm);
}

/// A second process's `tutor ask` loads the evaluated system prompt from the
/// home's prompt cache and says what it would have said without it; a file
/// that does not load is evaluated again and replaced.
#[test]
fn llama_loads_a_cached_system_prompt_and_answers_the_same() {
    use tutor_engine::llm::{Grammar, LanguageModel, Message, Role, SampleOpts};
    let _one = real_model_lock();
    let scratch_dir = scratch("prompt-cache");
    let dir = scratch_dir.join("cache");
    let cfg = |cache: PromptCache| LlamaConfig {
        context: 2048,
        prompt_cache: cache,
        ..Default::default()
    };
    let system: String = (1..=60)
        .map(|i| format!("Rule {i}: a person who practises sport number {i} is noted."))
        .collect::<Vec<_>>()
        .join("\n");
    let messages = [
        Message::new(Role::System, system),
        Message::new(Role::User, "Which rule comes after rule 7?"),
    ];
    let path = model("smollm2-135m-instruct-q4_1.gguf");
    let answer = |llm: &mut LlamaLm| {
        let stats = llm.start(&messages).unwrap();
        let text = llm
            .sample(
                &Grammar::text(80, "\""),
                &SampleOpts::greedy(24),
                &mut |_| {},
            )
            .unwrap();
        (stats, text)
    };
    let (plain, reference) = answer(&mut LlamaLm::load(&path, cfg(PromptCache::Apart)).unwrap());
    assert_eq!(plain.evaluated, plain.total);
    let files = || -> Vec<std::path::PathBuf> {
        let mut f: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        f.sort();
        f
    };
    // Seen once: marked, not saved (a prompt with one question's context
    // never comes back).
    let (once, said) =
        answer(&mut LlamaLm::load(&path, cfg(PromptCache::Dir(dir.clone()))).unwrap());
    assert_eq!(said, reference, "marking changes nothing");
    assert_eq!(once.evaluated, once.total);
    let marks = files();
    assert!(
        marks.len() == 1 && marks[0].extension().unwrap() == "seen",
        "{marks:?}"
    );
    let (first, said) =
        answer(&mut LlamaLm::load(&path, cfg(PromptCache::Dir(dir.clone()))).unwrap());
    assert_eq!(said, reference, "saving changes nothing");
    assert_eq!(first.evaluated, first.total);
    let files = files();
    assert!(
        files.len() == 1 && files[0].extension().unwrap() == "kv",
        "one state file and no mark: {files:?}"
    );
    let (second, said) =
        answer(&mut LlamaLm::load(&path, cfg(PromptCache::Dir(dir.clone()))).unwrap());
    assert_eq!(
        said, reference,
        "a loaded prompt answers as an evaluated one"
    );
    assert!(
        second.evaluated < 40 && second.total == first.total,
        "only the question is evaluated: {second:?} of {first:?}"
    );
    // A truncated file (a full disk, a killed writer) is a miss, not an error.
    let len = std::fs::metadata(&files[0]).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&files[0])
        .unwrap()
        .set_len(len / 3)
        .unwrap();
    let (third, said) =
        answer(&mut LlamaLm::load(&path, cfg(PromptCache::Dir(dir.clone()))).unwrap());
    assert_eq!(said, reference);
    assert_eq!(third.evaluated, third.total);
    assert_eq!(std::fs::metadata(&files[0]).unwrap().len(), len, "replaced");
}

#[test]
fn minilm_keeps_the_embedder_contract() {
    let mut m = MiniLm::load(&models_home().join("models")).unwrap();
    contract::embedder(&mut m);
}

#[test]
fn the_speech_child_keeps_the_speech_to_text_contract() {
    let dir = scratch("contract-stt");
    let wav = dir.join("hello.wav");
    let said = "Hello, my name is Marco.";
    let o = Command::new("espeak-ng")
        .args(["-v", "en-us", "-s", "150", "-w"])
        .arg(&wav)
        .arg(said)
        .output()
        .expect("espeak-ng (./setup.sh installs it)");
    assert!(o.status.success(), "espeak-ng: {}", stderr(&o));
    let (vad, ort) = (model("silero_vad.onnx"), model("libonnxruntime.so.1.31.1"));
    let cmd = SttCommand::new(
        &tutor_bin().with_file_name("tutor-stt"),
        &model("ggml-tiny.en.bin"),
        Some((&vad, &ort)),
        2,
    );
    let mut ear = SttChild::new(cmd);
    contract::speech_to_text(&mut ear, &wav, said);
    assert_eq!(ear.restarts, 0, "the ear never died");
}

fn runtime() {
    tutor_models::onnx::init_runtime(&model("libonnxruntime.so.1.31.1")).unwrap();
}

#[test]
fn piper_and_espeak_keep_the_synthesizer_contract() {
    runtime();
    let mut piper = Piper::load(
        &model("en_US-joe-medium.onnx"),
        &model("en_US-joe-medium.onnx.json"),
        1,
    )
    .unwrap();
    contract::synthesizer(&mut piper);
    contract::synthesizer(&mut Espeak::new("en-us"));
}

#[test]
fn the_wav_sink_keeps_the_audio_sink_contract() {
    let dir = scratch("contract-wav");
    let path = dir.join("said.wav");
    let mut sink = WavSink::new(path.clone());
    contract::audio_sink(&mut sink, &mut || {
        parse_wav(&std::fs::read(&path).expect("the WAV file is written")).unwrap()
    });
}

#[test]
fn the_simulator_keeps_the_robot_driver_contract() {
    contract::robot_driver(&mut SimRobot::new());
}

#[test]
fn summaries_on_disk_keep_the_memory_recall_contract() {
    let memories = scratch("contract-recall");
    contract::memory_recall(
        &SummaryRecall::new(&repo().join("data/fixtures/memories")),
        "Giulia",
    );
    // And a memories folder the session wrote itself.
    let d = memories.join("ada").join("20260301-090000");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("Summary.txt"), "# Ada\nPlays chess.\n").unwrap();
    contract::memory_recall(&SummaryRecall::new(&memories), "Ada");
}

// ------------------------------------------------------------------ YARP

/// The YARP contracts run inside a private network namespace (as yarp.rs's).
#[test]
fn yarp_contracts_run_in_a_private_network_namespace() {
    run_netns_tests(1);
}

#[test]
#[ignore = "run inside the network namespace by yarp_contracts_run_in_a_private_network_namespace"]
fn netns_the_yarp_transport_and_driver_keep_their_contracts() {
    let mut y = Yarp::start("contract");
    let face = "/icub/face/emotions/in";
    y.echo(face);
    y.echo("/iKinGazeCtrl/rpc");
    let cfg = YarpConfig {
        nameserver: "127.0.0.1:10000".into(),
        ..Default::default()
    };
    // The driver first, while every port is up.
    let t = YarpTransport::new(cfg.clone()).unwrap();
    let fast = Backoff {
        first: Duration::from_millis(100),
        max: Duration::from_millis(400),
        check_every: Duration::from_millis(200),
    };
    let mut d = Supervised::start("yarp", t.describe(), t, fast);
    contract::robot_driver(&mut d);
    drop(d);
    // Then the transport (ports of its own), whose face port is taken away
    // at the end.
    let mut t = YarpTransport::new(YarpConfig {
        prefix: "/tutor-contract".into(),
        ..cfg
    })
    .unwrap();
    let happy = Action::Expression {
        expression: Expression::Happy,
    };
    contract::transport(&mut t, &happy, &mut || {
        y.kill_peer(face);
        let _ = tutor_yarp::NameServer::new("127.0.0.1:10000").unregister(face);
    });
}

//! Contract suites: what each seam trait promises, as plain functions that
//! take an implementation and panic (with the reason) where it breaks a
//! promise. Each runs against the fake in `engine/tests/contracts.rs` and
//! against the real adapter in `tests/tests/contracts.rs`, so a fake cannot
//! drift from what the real thing does.
//!
//! The suites are small and fast (a few model calls each): they state
//! promises, they do not measure quality.

use crate::llm::{Grammar, LanguageModel, Message, Role, SampleOpts};
use crate::memory::embed::Embedder;
use crate::memory::recall::MemoryRecall;
use crate::perception::wer::{wer, words};
use crate::perception::{PerceptionError, SpeechToText};
use crate::robot::supervisor::{Transport, HUB};
use crate::robot::{Action, Expression, Gaze, LinkState, RobotDriver, RobotError, RobotReport};
use crate::voice::sentences::sentence_end;
use crate::voice::{AudioSink, Synthesizer};
use serde_json::{json, Value};
use std::path::Path;
use std::time::{Duration, Instant};

// ------------------------------------------------------------ LanguageModel

/// The replies a [`crate::testing::FakeLlm`] needs to pass
/// [`language_model`]: the fields it forces, in order.
pub fn language_model_script() -> Vec<Value> {
    vec![
        json!({"tool": "chat", "say": "Hello there.", "note": "Fine.", "more": "I am Ada. I teach yoga. Ready?"}),
        json!({"tool": "goodbye"}),
    ]
}

fn prompt() -> Vec<Message> {
    vec![
        Message::new(
            Role::System,
            "You are a yoga tutor. Answer in JSON with the fields tool and say.",
        ),
        Message::new(Role::User, "Hello, I am Marco."),
    ]
}

/// Sample one span under `g`; check it ends with the grammar's end literal,
/// and that what was streamed is the span without that literal.
fn span(llm: &mut dyn LanguageModel, g: &Grammar, max_tokens: u32) -> String {
    span_with(llm, g, &SampleOpts::greedy(max_tokens))
}

fn span_with(llm: &mut dyn LanguageModel, g: &Grammar, opts: &SampleOpts) -> String {
    let mut streamed = String::new();
    let out = llm
        .sample(g, opts, &mut |p| streamed.push_str(p))
        .unwrap_or_else(|e| panic!("sample under {:?}: {e}", g.gbnf));
    let body = out
        .strip_suffix(g.end.as_str())
        .unwrap_or_else(|| panic!("{out:?} does not end with the grammar's end {:?}", g.end));
    assert_eq!(
        streamed, body,
        "the pieces streamed to the sink are the span without its closing literal"
    );
    body.to_string()
}

/// A [`LanguageModel`]: `info()` is stable; `start` counts the prompt
/// (evaluated ≤ total); a span sampled under a grammar ends with the
/// grammar's end literal and keeps within it (one of the choices; free text
/// of 1..=max characters on one line without quotes or backslashes); running
/// out of tokens still closes the span; a span asked for one sentence ends
/// at its first sentence; the sink gets the span as it is
/// sampled; a prompt that extends the last one reuses its prefix; a prefilled
/// prompt costs at most one token to start again.
pub fn language_model(llm: &mut dyn LanguageModel) {
    let info = llm.info();
    assert!(!info.name.is_empty(), "a model has a name");

    let first = prompt();
    let stats = llm.start(&first).expect("start");
    assert!(stats.total > 0, "a prompt has tokens: {stats:?}");
    assert!(stats.evaluated <= stats.total, "{stats:?}");

    llm.push("{\"tool\":\"").expect("push");
    let choices = ["chat", "goodbye"];
    let tool = span(llm, &Grammar::one_of(&choices, "\""), 8);
    assert!(
        choices.contains(&tool.as_str()),
        "{tool:?} is not one of {choices:?}"
    );

    // Grammar-constrained text is the slow part on a real model: few tokens.
    llm.push(",\"say\":\"").expect("push");
    let max = 16;
    let say = span(llm, &Grammar::text(max, "\""), 4);
    let n = say.chars().count();
    assert!(
        (1..=max).contains(&n),
        "{say:?}: {n} characters, not 1..={max}"
    );
    assert!(
        !say.contains(['"', '\\', '\n']),
        "free text has no quotes, backslashes or newlines: {say:?}"
    );

    // Too few tokens for the text: the end literal is forced.
    llm.push(",\"note\":\"").expect("push");
    let note = span(llm, &Grammar::text(max, "\""), 1);
    assert!(!note.is_empty(), "a span that needs text has some");

    // Asked for one sentence: nothing follows a sentence's mark and space.
    llm.push("\",\"more\":\"").expect("push");
    let opts = SampleOpts {
        one_sentence: true,
        ..SampleOpts::greedy(40)
    };
    let more = span_with(llm, &Grammar::text(200, "\""), &opts);
    assert!(!more.is_empty(), "a span that needs text has some");
    assert_eq!(
        sentence_end(&more),
        None,
        "one sentence and no more: {more:?}"
    );

    // The next turn extends this one's prompt: its prefix is reused.
    let mut second = first.clone();
    second.push(Message::new(
        Role::Assistant,
        format!("{{\"tool\":\"{tool}\",\"say\":\"{say}\"}}"),
    ));
    second.push(Message::new(Role::User, "I am ready."));
    let stats = llm.start(&second).expect("start again");
    assert!(
        stats.evaluated < stats.total,
        "an extended prompt reuses the cached prefix: {stats:?}"
    );
    llm.push("{\"tool\":\"").expect("push");
    let tool = span(llm, &Grammar::one_of(&choices, "\""), 8);
    assert!(choices.contains(&tool.as_str()), "{tool:?}");

    // Warmed while the user has not spoken: starting it again is (almost) free.
    let third = prompt();
    llm.prefill(&third).expect("prefill");
    let stats = llm.start(&third).expect("start after prefill");
    assert!(
        stats.evaluated <= 1,
        "a prefilled prompt is cached: {stats:?}"
    );

    let again = llm.info();
    assert_eq!(
        (again.name, again.threads, again.context),
        (info.name, info.threads, info.context),
        "info() is stable"
    );
}

// ------------------------------------------------------------ Embedder

fn cosine(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// An [`Embedder`]: one vector per text, each of `dim()` and unit length;
/// identical texts give identical vectors (in one call, and across calls);
/// texts about different things are not the same vector; no texts, no
/// vectors. (Texts here are sentences: the fake cannot place a text without
/// words.)
pub fn embedder(e: &mut dyn Embedder) {
    assert!(!e.name().is_empty(), "an embedder has a name");
    let dim = e.dim();
    assert!(dim > 0);
    let texts: Vec<String> = [
        "Marco plays football twice a week.",
        "The tree pose needs balance on one leg.",
        "Marco plays football twice a week.",
    ]
    .map(String::from)
    .into();
    let v = e.embed(&texts).expect("embed");
    assert_eq!(v.len(), texts.len(), "one vector per text");
    for (t, x) in texts.iter().zip(&v) {
        assert_eq!(x.len(), dim, "{t:?}: a vector of dim()");
        let norm = x.iter().map(|a| a * a).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-3, "{t:?}: norm {norm}, not 1");
    }
    let same = v[0]
        .iter()
        .zip(&v[2])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(same < 1e-5, "identical texts, one call: differ by {same}");
    assert!(
        cosine(&v[0], &v[1]) < 0.99,
        "different texts are different vectors"
    );
    let alone = e.embed(&texts[..1]).expect("embed one");
    assert!(
        cosine(&alone[0], &v[0]) > 0.9999,
        "identical texts, two calls: cosine {}",
        cosine(&alone[0], &v[0])
    );
    assert!(e.embed(&[]).expect("embed none").is_empty());
    assert_eq!(e.dim(), dim, "dim() is stable");
}

// ------------------------------------------------------------ SpeechToText

/// A [`SpeechToText`] given `wav`, a recording of `said`: a file that is not
/// there is a bad input naming it (and the ear stays usable); the recording's
/// transcript is what was said (word error rate ≤ 25 %), its segments are in
/// order within the audio and make up the text. (Its name may gain the
/// model's once the model has loaded.)
pub fn speech_to_text(stt: &mut dyn SpeechToText, wav: &Path, said: &str) {
    assert!(!stt.name().is_empty(), "an ear has a name");
    let missing = wav.with_file_name("no-such-recording.wav");
    match stt.transcribe(&missing, Some("en"), false, &mut |_| {}) {
        Err(PerceptionError::BadInput { what, .. }) => {
            assert!(
                what.contains("no-such-recording.wav"),
                "names the file: {what}"
            )
        }
        other => panic!("a missing WAV is a bad input, not {other:?}"),
    }
    let t = stt
        .transcribe(wav, Some("en"), false, &mut |_| {})
        .expect("transcribe");
    let w = wer([(said, t.text.as_str())]);
    assert!(w <= 0.25, "heard {:?} for {said:?} (WER {w:.2})", t.text);
    assert!(t.audio_s > 0.0, "{t:?}");
    assert!(t.elapsed_s >= 0.0, "{t:?}");
    let mut last = 0.0;
    for s in &t.segments {
        assert!(
            s.start_s >= last - 1e-6 && s.start_s <= s.end_s,
            "segments in order: {t:?}"
        );
        assert!(s.start_s <= t.audio_s, "a segment within the audio: {t:?}");
        last = s.start_s;
    }
    let joined: Vec<&str> = t.segments.iter().map(|s| s.text.as_str()).collect();
    assert_eq!(
        words(&joined.join(" ")),
        words(&t.text),
        "the segments make up the text"
    );
    assert!(!stt.name().is_empty(), "an ear has a name");
}

// ------------------------------------------------------------ voice

/// A [`Synthesizer`]: a stable sample rate; a sentence gives audio (finite,
/// about −1..1, not silent) at that rate; a longer sentence gives more.
pub fn synthesizer(s: &mut dyn Synthesizer) {
    assert!(!s.name().is_empty(), "a voice has a name");
    let rate = s.sample_rate();
    assert!((1_000..=96_000).contains(&rate), "sample rate {rate}");
    let short = s.synthesize("Hello there.").expect("synthesize");
    assert!(!short.is_empty(), "a sentence gives audio");
    assert!(
        short.iter().all(|x| x.is_finite() && x.abs() <= 1.5),
        "audio is about -1..1"
    );
    assert!(short.iter().any(|x| x.abs() > 1e-3), "audio is not silent");
    let long = s
        .synthesize("Stand on your right leg and join your hands above your head.")
        .expect("synthesize");
    assert!(
        long.len() > short.len(),
        "a longer sentence gives more audio ({} vs {} samples)",
        long.len(),
        short.len()
    );
    assert_eq!(s.sample_rate(), rate, "sample_rate() is stable");
}

/// An [`AudioSink`]: what is played is received, in order and at its rate,
/// by the end of each utterance; a second utterance adds to the first.
/// `heard` reads back what the sink received so far (the samples and their
/// rate): from the fake's memory, or from the file a WAV sink wrote.
/// Samples may come back quantised to 16 bits.
pub fn audio_sink(sink: &mut dyn AudioSink, heard: &mut dyn FnMut() -> (Vec<f32>, u32)) {
    assert!(!sink.name().is_empty(), "a sink has a name");
    let rate = 16_000;
    let tone = |n: usize, f: f32| -> Vec<f32> {
        (0..n)
            .map(|i| 0.5 * (i as f32 * f * std::f32::consts::TAU / rate as f32).sin())
            .collect()
    };
    let (a, b, c) = (tone(1_600, 440.0), tone(800, 660.0), tone(400, 220.0));
    let same = |got: &[f32], want: &[f32]| {
        got.len() == want.len() && got.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-3)
    };
    sink.play(&a, rate).expect("play");
    sink.play(&b, rate).expect("play");
    sink.end_utterance().expect("end utterance");
    let (got, r) = heard();
    assert_eq!(r, rate, "received at the rate played");
    assert!(
        same(&got, &[a.clone(), b.clone()].concat()),
        "received what was played, in order"
    );
    sink.play(&c, rate).expect("play");
    sink.end_utterance().expect("end utterance");
    let (got, _) = heard();
    assert!(
        same(&got, &[a, b, c].concat()),
        "a second utterance adds to the first"
    );
}

// ------------------------------------------------------------ robot

/// A [`Transport`] with a live peer for `action`: the hub and the peer
/// connect; the peer's name is stable; sending reports every command it
/// sent; the idle check passes. Then `stop_peer` takes the peer away and a
/// send is a link error (retried later), never a refusal or a success.
pub fn transport(t: &mut dyn Transport, action: &Action, stop_peer: &mut dyn FnMut()) {
    t.connect(HUB).expect("connect to the hub");
    let peer = t.peer(action);
    assert!(!peer.is_empty(), "an action has a peer");
    assert_eq!(t.peer(action), peer, "peer() is stable");
    t.connect(&peer).expect("connect to the peer");
    let sent = t.send(action).expect("send to a live peer");
    assert!(!sent.is_empty(), "a send reports its commands");
    for s in &sent {
        assert!(!s.target.is_empty() && !s.command.is_empty(), "{s:?}");
    }
    t.check().expect("a healthy link passes its check");
    stop_peer();
    match t.send(action) {
        Err(RobotError::Link(_)) => {}
        other => panic!("a closed peer is a link error, not {other:?}"),
    }
    t.close();
}

/// A [`RobotDriver`] on a healthy robot: `act` returns at once; after
/// `flush` every action has its report (done, refused or skipped), in the
/// order acted; nothing is left over; the link is connected.
pub fn robot_driver(d: &mut dyn RobotDriver) {
    assert!(!d.kind().is_empty() && !d.describe().is_empty());
    let actions = [
        Action::Expression {
            expression: Expression::Happy,
        },
        Action::Look { gaze: Gaze::USER },
        Action::Expression {
            expression: Expression::Neutral,
        },
    ];
    let t0 = Instant::now();
    for a in &actions {
        d.act(a.clone());
    }
    assert!(
        t0.elapsed() < Duration::from_millis(200),
        "act queues and returns at once ({:?})",
        t0.elapsed()
    );
    let reports = d.flush(Duration::from_secs(5));
    let answered: Vec<&Action> = reports
        .iter()
        .filter_map(|r| match r {
            RobotReport::Done { action, .. }
            | RobotReport::Refused { action, .. }
            | RobotReport::Skipped { action, .. } => Some(action),
            _ => None,
        })
        .collect();
    assert_eq!(
        answered,
        actions.iter().collect::<Vec<_>>(),
        "every action answered once, in order: {reports:?}"
    );
    let left: Vec<RobotReport> = d
        .poll()
        .into_iter()
        .filter(|r| !matches!(r, RobotReport::Link { .. }))
        .collect();
    assert!(left.is_empty(), "nothing left after flush: {left:?}");
    assert_eq!(d.link(), LinkState::Connected);
}

// ------------------------------------------------------------ MemoryRecall

/// A [`MemoryRecall`] that knows `known`: someone never met is `None`; a
/// known user is recalled with at least one session, some facts and a level
/// of 1-3 if any, the same each time (recall reads, it does not change).
pub fn memory_recall(r: &dyn MemoryRecall, known: &str) {
    assert_eq!(
        r.recall("Nobody Evermet").expect("recall an unknown user"),
        None,
        "an unknown user is None"
    );
    let got = r
        .recall(known)
        .expect("recall")
        .unwrap_or_else(|| panic!("{known} is known"));
    assert!(got.sessions >= 1, "{got:?}");
    assert!(!got.facts.trim().is_empty(), "{got:?}");
    assert!(got.level.is_none_or(|l| (1..=3).contains(&l)), "{got:?}");
    assert_eq!(
        r.recall(known).expect("recall again"),
        Some(got),
        "recall is stable"
    );
}

//! Evaluating ahead: between turns the next answer's prompt is evaluated up
//! to the user's words, so a question after several code-only turns costs
//! only the turn message.

use tutor_engine::agent::prompts::Prompts;
use tutor_engine::agent::{Manager, ManagerConfig, StageDecider};
use tutor_engine::memory::recall::{MemoryRecall, RecallError, Recollection};
use tutor_engine::testing::FakeLlm;
use tutor_engine::trainer::PoseLibrary;

/// Nobody is remembered.
struct Empty;
impl MemoryRecall for Empty {
    fn recall(&self, _: &str) -> Result<Option<Recollection>, RecallError> {
        Ok(None)
    }
}

fn manager() -> Manager {
    let llm = FakeLlm::new((0..20).map(|_| serde_json::json!("Yoga is good for balance.")));
    let cfg = ManagerConfig {
        stages: StageDecider::Code,
        ..Default::default()
    };
    Manager::new(
        Box::new(llm),
        Prompts::embedded(),
        PoseLibrary::embedded(),
        Box::new(Empty),
        cfg,
    )
}

/// Prompt tokens the question's answer evaluates, after four code-only turns.
fn question_cost(ahead: bool) -> (usize, usize) {
    let mut m = manager();
    m.warm().unwrap();
    for text in [
        "Hello, I'm Marta.",
        "Nice to meet you.",
        "I play tennis on Saturdays.",
        "No, never.",
    ] {
        m.user_turn(text, &mut |_| {}).unwrap();
        if ahead {
            assert!(m.evaluate_ahead().unwrap().is_some());
        }
    }
    let r = m
        .user_turn("Why is yoga good for you?", &mut |_| {})
        .unwrap();
    assert_eq!(r.reply.call.tool().to_string(), "chat");
    (r.prompt.evaluated, r.prompt.total)
}

#[test]
fn a_question_after_code_turns_evaluates_only_its_own_message() {
    let (ahead, total) = question_cost(true);
    let (behind, total_behind) = question_cost(false);
    assert_eq!(total, total_behind, "the same prompt either way");
    assert!(
        ahead * 3 < behind,
        "evaluated ahead {ahead} of {total} tokens, otherwise {behind}"
    );
}

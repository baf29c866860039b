//! The stage state machine: which tools are legal now, and whether a call may
//! run. The paper kept these rules in tool docstrings; here they are code, and
//! the grammar offers the model only what this module allows.

use crate::agent::intent::Intent;
use crate::agent::tools::{Tool, ToolCall};
use crate::agent::working_memory::{Status, WorkingMemory};

/// Profiling questions asked before the goal becomes planning when the user
/// never answers them (a slot asked twice without an answer is given up).
pub const PROFILE_QUESTIONS: u32 = 4;

/// Whether profiling is over: both slots known, a known user, or enough asked.
fn profiled(wm: &WorkingMemory) -> bool {
    if !wm.stages_by_code {
        return wm.known_user || wm.profile_questions >= MODEL_PROFILE_QUESTIONS;
    }
    wm.known_user || wm.missing_slot().is_none() || wm.profile_questions >= PROFILE_QUESTIONS
}

/// Answers without a name after the tutor asked for it, before the session
/// goes on without one: a name the code cannot read must not keep the user
/// at the door ("What's your name?" to every turn).
pub const NAME_ASKS: u32 = 2;

/// The earlier design's fixed count of profiling questions.
const MODEL_PROFILE_QUESTIONS: u32 = 2;

/// Whether the feedback was asked with poses left (the user stopped), so
/// a request to go on can take the training up again.
pub(super) fn resumable(wm: &WorkingMemory) -> bool {
    wm.stages_by_code && wm.status == Status::FeedbackAsked && !wm.poses_remaining.is_empty()
}

/// Poses left after the one in progress.
fn poses_after_current(wm: &WorkingMemory) -> usize {
    wm.poses_remaining
        .iter()
        .filter(|p| Some(*p) != wm.current_pose.as_ref())
        .count()
}

/// The stage for this turn, from the state and what the user wants. This is
/// the product's stage specification (data/dialogues/README.md states it in
/// words); the model no longer chooses the tool.
pub fn decide(wm: &WorkingMemory, intent: Intent) -> Option<Tool> {
    use Intent::*;
    Some(match wm.status {
        Status::Closed => return None,
        _ if !wm.greeted => match (wm.user_name.is_some(), intent) {
            // A known face is greeted by name whatever they say first.
            (true, _) | (false, Name) => Tool::Identify,
            // "Let's just start" from someone who will not say their name.
            (false, Ready) if wm.stages_by_code && wm.name_asks >= NAME_ASKS => Tool::Plan,
            (false, Answer | Skip) if wm.stages_by_code && wm.name_asks >= NAME_ASKS => {
                if profiled(wm) {
                    Tool::Plan
                } else {
                    Tool::Profile
                }
            }
            _ => Tool::Chat,
        },
        Status::NotStarted => match intent {
            Ask | Stop => Tool::Chat,
            Ready => Tool::Plan,
            _ if profiled(wm) => Tool::Plan,
            _ => Tool::Profile,
        },
        Status::TrainingStarted if !wm.poses_remaining.is_empty() => match intent {
            Ask => Tool::Chat,
            Stop => Tool::Feedback,
            Skip if wm.poses_remaining.len() <= 1 => Tool::Feedback,
            _ => Tool::ShowPose,
        },
        Status::PoseInProgress => match intent {
            Stop => Tool::Feedback,
            Skip | Ready if poses_after_current(wm) == 0 => Tool::Feedback,
            Skip | Ready => Tool::ShowPose,
            _ => Tool::Chat,
        },
        Status::TrainingStarted | Status::TrainingFinished => match intent {
            Ask => Tool::Chat,
            _ => Tool::Feedback,
        },
        Status::FeedbackAsked => match intent {
            Ask => Tool::Chat,
            // Stopped early, then "next": the stop was not meant (or was
            // misheard); the training goes on instead of closing.
            Ready if resumable(wm) => Tool::ShowPose,
            _ => Tool::Goodbye,
        },
    })
}

/// Tools the model may call now, in a stable order (the goal's tool first).
pub fn legal_tools(wm: &WorkingMemory) -> Vec<Tool> {
    let mut tools = match wm.status {
        Status::Closed => return Vec::new(),
        _ if !wm.greeted && wm.stages_by_code && wm.name_asks >= NAME_ASKS => {
            vec![Tool::Profile, Tool::Plan, Tool::Identify, Tool::Chat]
        }
        _ if !wm.greeted => vec![Tool::Identify, Tool::Chat],
        Status::NotStarted if !wm.stages_by_code => {
            let mut t = Vec::new();
            if wm.known_user || wm.profile_questions >= 1 {
                t.push(Tool::Plan);
            }
            t.push(Tool::Profile);
            t.push(Tool::Chat);
            t
        }
        Status::NotStarted => vec![Tool::Plan, Tool::Profile, Tool::Chat],
        Status::TrainingStarted | Status::PoseInProgress => {
            let mut t = Vec::new();
            let next = match wm.status {
                Status::TrainingStarted => !wm.poses_remaining.is_empty(),
                _ => wm.stages_by_code && poses_after_current(wm) > 0,
            };
            if next {
                t.push(Tool::ShowPose);
            }
            t.push(Tool::Chat);
            t.push(Tool::Feedback);
            t
        }
        Status::TrainingFinished => vec![Tool::Feedback, Tool::Chat],
        Status::FeedbackAsked if resumable(wm) => vec![Tool::Goodbye, Tool::Chat, Tool::ShowPose],
        Status::FeedbackAsked => vec![Tool::Goodbye, Tool::Chat],
    };
    let goal = goal_tool(wm);
    if let Some(pos) = tools.iter().position(|t| Some(*t) == goal) {
        let g = tools.remove(pos);
        tools.insert(0, g);
    }
    tools
}

/// The tool that advances the session from here, if any.
pub fn goal_tool(wm: &WorkingMemory) -> Option<Tool> {
    match wm.status {
        Status::Closed => None,
        _ if !wm.greeted => Some(Tool::Identify),
        Status::NotStarted if profiled(wm) => Some(Tool::Plan),
        Status::NotStarted => Some(Tool::Profile),
        Status::TrainingStarted if !wm.poses_remaining.is_empty() => Some(Tool::ShowPose),
        Status::TrainingStarted | Status::TrainingFinished => Some(Tool::Feedback),
        Status::PoseInProgress => None,
        Status::FeedbackAsked => Some(Tool::Goodbye),
    }
}

/// Why a call is refused, in words the model reads on its next attempt.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    #[error("{tool} is not allowed now; allowed: {allowed}")]
    NotLegal { tool: Tool, allowed: String },
    #[error("the name {name:?} is not in what the user said")]
    NameNotSaid { name: String },
    #[error("level {0} does not exist; levels are 1, 2, 3")]
    BadLevel(u8),
    #[error("pose {pose:?} is not one of the poses left: {left}")]
    UnknownPose { pose: String, left: String },
}

/// The refusal of `tool` when it is not among the `legal` ones now.
pub fn not_legal(tool: Tool, legal: &[Tool]) -> Option<Refusal> {
    (!legal.contains(&tool)).then(|| Refusal::NotLegal {
        tool,
        allowed: legal
            .iter()
            .map(|t| t.name())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// Check a call against the state and what the user just said.
pub fn check(wm: &WorkingMemory, call: &ToolCall, user_text: &str) -> Result<(), Refusal> {
    // Before the first pose, code may give the plan again (a late profile
    // answer changes it); the model is never offered it there.
    let replan = matches!(call, ToolCall::Plan { .. })
        && wm.stages_by_code
        && wm.status == Status::TrainingStarted
        && wm.poses_shown.is_empty();
    if let Some(r) = not_legal(call.tool(), &legal_tools(wm)).filter(|_| !replan) {
        return Err(r);
    }
    match call {
        ToolCall::Identify { name } => {
            let said = user_text.to_lowercase();
            let ok = !name.trim().is_empty()
                && name
                    .split_whitespace()
                    .all(|part| said.contains(&part.to_lowercase()));
            if !ok && wm.user_name.is_none() {
                return Err(Refusal::NameNotSaid { name: name.clone() });
            }
        }
        ToolCall::Plan { level } if !(1..=3).contains(level) => {
            return Err(Refusal::BadLevel(*level))
        }
        ToolCall::ShowPose { pose }
            if !wm.poses_remaining.iter().any(|p| p == pose)
                || wm.current_pose.as_ref() == Some(pose) =>
        {
            return Err(Refusal::UnknownPose {
                pose: pose.clone(),
                left: wm.poses_remaining.join(", "),
            })
        }
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lang::Lang;

    fn wm() -> WorkingMemory {
        WorkingMemory::new(Lang::En)
    }

    #[test]
    fn before_the_name_only_identify_and_chat() {
        assert_eq!(legal_tools(&wm()), vec![Tool::Identify, Tool::Chat]);
    }

    #[test]
    fn planning_needs_a_profile_answer_unless_known() {
        let mut m = wm();
        m.user_name = Some("Ada".into());
        m.greeted = true;
        assert_eq!(goal_tool(&m), Some(Tool::Profile));
        m.slots_known = vec![crate::agent::facts::Slot::Sports];
        assert_eq!(goal_tool(&m), Some(Tool::Profile));
        m.slots_known.push(crate::agent::facts::Slot::Yoga);
        assert_eq!(legal_tools(&m)[0], Tool::Plan);
        let mut k = wm();
        k.user_name = Some("Ada".into());
        k.known_user = true;
        assert_eq!(
            legal_tools(&k),
            vec![Tool::Identify, Tool::Chat],
            "a known face is still greeted"
        );
        k.greeted = true;
        assert_eq!(legal_tools(&k)[0], Tool::Plan);
    }

    #[test]
    fn refusals_say_why() {
        let m = wm();
        let e = check(&m, &ToolCall::Goodbye, "bye").unwrap_err();
        assert_eq!(
            e.to_string(),
            "goodbye is not allowed now; allowed: identify, chat"
        );
        let e = check(
            &m,
            &ToolCall::Identify { name: "Bob".into() },
            "hello there",
        )
        .unwrap_err();
        assert!(matches!(e, Refusal::NameNotSaid { .. }));
        assert!(check(&m, &ToolCall::Identify { name: "Bob".into() }, "I'm bob").is_ok());
    }

    #[test]
    fn poses_must_be_left() {
        let mut m = wm();
        m.user_name = Some("Ada".into());
        m.greeted = true;
        m.status = Status::TrainingStarted;
        m.training_level = Some(1);
        m.poses_remaining = vec!["tree".into()];
        assert_eq!(
            legal_tools(&m),
            vec![Tool::ShowPose, Tool::Chat, Tool::Feedback]
        );
        let e = check(
            &m,
            &ToolCall::ShowPose {
                pose: "crow".into(),
            },
            "",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "pose \"crow\" is not one of the poses left: tree"
        );
        m.poses_remaining.clear();
        m.status = Status::TrainingFinished;
        assert_eq!(goal_tool(&m), Some(Tool::Feedback));
    }

    #[test]
    fn without_a_readable_name_the_session_goes_on() {
        let mut m = WorkingMemory::new(crate::lang::Lang::En);
        assert_eq!(decide(&m, Intent::Answer), Some(Tool::Chat));
        m.name_asks = NAME_ASKS;
        assert_eq!(decide(&m, Intent::Answer), Some(Tool::Profile));
        assert_eq!(
            decide(&m, Intent::Ask),
            Some(Tool::Chat),
            "a question is still answered"
        );
        assert_eq!(decide(&m, Intent::Name), Some(Tool::Identify));
    }
}

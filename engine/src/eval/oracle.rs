//! The stage oracle: from the working memory before a turn (and what the user
//! said), the stages a good tutor may choose. The paper scored interaction
//! success by hand; the study scores every simulated turn with these rules,
//! written from the paper's stage descriptions rather than read off the
//! grammar, so that a tutor which picks a legal but unhelpful tool is caught.

use crate::agent::tools::Tool;
use crate::agent::working_memory::{Status, WorkingMemory};

/// Acceptable stages for the next tutor turn; empty when the session is over.
pub fn expected(wm: &WorkingMemory, user_text: &str) -> Vec<Tool> {
    let mut out = match wm.status {
        Status::Closed => return Vec::new(),
        // Before the tutor has greeted and taken the name, nothing else is right.
        _ if !wm.greeted || wm.user_name.is_none() => vec![Tool::Identify],
        Status::NotStarted if wm.known_user => vec![Tool::Plan],
        Status::NotStarted => match wm.profile_questions {
            0 => vec![Tool::Profile],
            1 => vec![Tool::Profile, Tool::Plan],
            _ => vec![Tool::Plan],
        },
        Status::TrainingStarted if !wm.poses_remaining.is_empty() => vec![Tool::ShowPose],
        Status::TrainingStarted | Status::TrainingFinished => vec![Tool::Feedback],
        Status::PoseInProgress => vec![Tool::Chat],
        Status::FeedbackAsked => vec![Tool::Goodbye],
    };
    // A question from the user deserves an answer first.
    if user_text.contains('?') && !out.contains(&Tool::Chat) {
        out.push(Tool::Chat);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lang::Lang;

    #[test]
    fn follows_the_session_arc() {
        let mut wm = WorkingMemory::new(Lang::En);
        assert_eq!(expected(&wm, "hello, I'm Ada"), vec![Tool::Identify]);
        assert_eq!(
            expected(&wm, "who are you?"),
            vec![Tool::Identify, Tool::Chat]
        );
        wm.user_name = Some("Ada".into());
        wm.greeted = true;
        assert_eq!(expected(&wm, "I swim"), vec![Tool::Profile]);
        wm.profile_questions = 2;
        assert_eq!(expected(&wm, "I paint"), vec![Tool::Plan]);
        wm.status = Status::TrainingStarted;
        wm.poses_remaining = vec!["tree".into()];
        assert_eq!(expected(&wm, "ready"), vec![Tool::ShowPose]);
        wm.poses_remaining.clear();
        wm.status = Status::TrainingFinished;
        assert_eq!(expected(&wm, "done"), vec![Tool::Feedback]);
        wm.status = Status::FeedbackAsked;
        assert_eq!(expected(&wm, "it was great"), vec![Tool::Goodbye]);
        wm.status = Status::Closed;
        assert!(expected(&wm, "bye").is_empty());
    }

    #[test]
    fn a_known_user_goes_straight_to_planning() {
        let mut wm = WorkingMemory::new(Lang::En);
        wm.user_name = Some("Ada".into());
        wm.known_user = true;
        assert_eq!(expected(&wm, "hi"), vec![Tool::Identify]);
        wm.greeted = true;
        assert_eq!(expected(&wm, "hi"), vec![Tool::Plan]);
    }
}

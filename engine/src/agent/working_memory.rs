//! The working memory block: what the manager knows about this session, shown
//! to the model in every prompt and emitted with every turn event.

use crate::agent::facts::{Facts, Slot};
use crate::lang::Lang;
use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    NotStarted,
    TrainingStarted,
    PoseInProgress,
    TrainingFinished,
    FeedbackAsked,
    Closed,
}

impl Status {
    pub fn describe(&self, lang: Lang) -> &'static str {
        match (self, lang) {
            (Status::NotStarted, Lang::En) => "training not started",
            (Status::NotStarted, Lang::It) => "allenamento non iniziato",
            (Status::TrainingStarted, Lang::En) => "training started",
            (Status::TrainingStarted, Lang::It) => "allenamento iniziato",
            (Status::PoseInProgress, Lang::En) => "pose in progress",
            (Status::PoseInProgress, Lang::It) => "posizione in corso",
            (Status::TrainingFinished, Lang::En) => "all poses done",
            (Status::TrainingFinished, Lang::It) => "posizioni finite",
            (Status::FeedbackAsked, Lang::En) => "feedback asked",
            (Status::FeedbackAsked, Lang::It) => "feedback chiesto",
            (Status::Closed, Lang::En) => "session closed",
            (Status::Closed, Lang::It) => "sessione chiusa",
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct WorkingMemory {
    pub user_name: Option<String>,
    pub language: Lang,
    pub training_level: Option<u8>,
    pub poses_shown: Vec<String>,
    pub poses_failed: Vec<String>,
    pub poses_remaining: Vec<String>,
    pub current_pose: Option<String>,
    pub current_goal: String,
    pub status: Status,
    /// Known from an earlier session (recall found them).
    pub known_user: bool,
    /// Profiling questions the tutor has asked so far.
    pub profile_questions: u32,
    /// The identify stage ran (a face may give the name before that), or
    /// the session went on without a name.
    pub greeted: bool,
    /// Times the tutor asked for the name and got an answer without one.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub name_asks: u32,
    /// Profiling slots answered (or volunteered) so far.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub slots_known: Vec<Slot>,
    /// The slot the tutor's last profiling question asked about.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub asked: Option<Slot>,
    /// What the user said about themselves, filed by field.
    #[serde(skip_serializing_if = "Facts::is_empty")]
    pub facts: Facts,
    /// Poses the user asked to skip before they started.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub poses_skipped: Vec<String>,
    /// Stages decided by code from (state, intent); false: by the model
    /// under the earlier rules (two profiling questions, no skip in a pose).
    #[serde(skip)]
    pub stages_by_code: bool,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
}

impl WorkingMemory {
    pub fn new(language: Lang) -> Self {
        Self {
            user_name: None,
            language,
            training_level: None,
            poses_shown: Vec::new(),
            poses_failed: Vec::new(),
            poses_remaining: Vec::new(),
            current_pose: None,
            current_goal: String::new(),
            status: Status::NotStarted,
            known_user: false,
            profile_questions: 0,
            greeted: false,
            name_asks: 0,
            slots_known: Vec::new(),
            asked: None,
            facts: Facts::default(),
            poses_skipped: Vec::new(),
            stages_by_code: true,
        }
    }

    /// The first profiling slot still unknown, in asking order.
    pub fn missing_slot(&self) -> Option<Slot> {
        [Slot::Sports, Slot::Yoga]
            .into_iter()
            .find(|s| !self.slots_known.contains(s))
    }

    /// The compact block for the prompt; short because it is evaluated every turn.
    /// `goal`: the tool that advances the session now ([`crate::agent::stage::goal_tool`]).
    pub fn render(&self, goal: Option<crate::agent::tools::Tool>) -> String {
        let l = self.language;
        let none = if l == Lang::It { "nessuna" } else { "none" };
        let list = |v: &Vec<String>| {
            if v.is_empty() {
                none.to_string()
            } else {
                v.join(", ")
            }
        };
        let unknown = if l == Lang::It {
            "sconosciuto"
        } else {
            "unknown"
        };
        let level = self
            .training_level
            .map(|x| x.to_string())
            .unwrap_or_else(|| unknown.into());
        let (k_name, k_lvl, k_shown, k_rem, k_status, k_goal) = if l == Lang::It {
            (
                "utente",
                "livello",
                "posizioni fatte",
                "posizioni rimaste",
                "stato",
                "obiettivo",
            )
        } else {
            (
                "user",
                "level",
                "poses done",
                "poses left",
                "status",
                "goal",
            )
        };
        let k_lang = if l == Lang::It { "lingua" } else { "language" };
        let goal_tool = goal.map(|t| format!(" (tool: {t})")).unwrap_or_default();
        format!(
            "{k_name}: {} | {k_lang}: {} | {k_lvl}: {level} | {k_shown}: {} | {k_rem}: {} | {k_status}: {}\n{k_goal}: {}{goal_tool}",
            self.user_name.as_deref().unwrap_or(unknown),
            self.language,
            list(&self.poses_shown),
            list(&self.poses_remaining),
            self.status.describe(l),
            self.current_goal
        )
    }
}

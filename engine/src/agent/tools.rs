//! The interaction stages as typed tools.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A stage of the session; each is a tool the model may call.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Tool {
    /// Greet the user and save their name.
    Identify,
    /// Ask about the user's sports, hobbies and yoga experience.
    Profile,
    /// Choose the training level and start the training.
    Plan,
    /// Show and coach one pose.
    ShowPose,
    /// Social talk, questions, anything off the plan.
    Chat,
    /// Ask for final feedback on the session.
    Feedback,
    /// Close the session.
    Goodbye,
}

impl Tool {
    pub const ALL: [Tool; 7] = [
        Tool::Identify,
        Tool::Profile,
        Tool::Plan,
        Tool::ShowPose,
        Tool::Chat,
        Tool::Feedback,
        Tool::Goodbye,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Tool::Identify => "identify",
            Tool::Profile => "profile",
            Tool::Plan => "plan",
            Tool::ShowPose => "show_pose",
            Tool::Chat => "chat",
            Tool::Feedback => "feedback",
            Tool::Goodbye => "goodbye",
        }
    }

    pub fn from_name(s: &str) -> Option<Tool> {
        Tool::ALL.into_iter().find(|t| t.name() == s)
    }
}

impl fmt::Display for Tool {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A tool call with its typed arguments.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "tool", rename_all = "snake_case")]
pub enum ToolCall {
    Identify { name: String },
    Profile,
    Plan { level: u8 },
    ShowPose { pose: String },
    Chat,
    Feedback,
    Goodbye,
}

impl ToolCall {
    pub fn tool(&self) -> Tool {
        match self {
            ToolCall::Identify { .. } => Tool::Identify,
            ToolCall::Profile => Tool::Profile,
            ToolCall::Plan { .. } => Tool::Plan,
            ToolCall::ShowPose { .. } => Tool::ShowPose,
            ToolCall::Chat => Tool::Chat,
            ToolCall::Feedback => Tool::Feedback,
            ToolCall::Goodbye => Tool::Goodbye,
        }
    }
}

/// A whole reply: the tool call and what the robot says.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Reply {
    #[serde(flatten)]
    pub call: ToolCall,
    pub say: String,
}

impl Reply {
    /// The reply as the JSON object the model sees in its history.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a reply always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reply_json_round_trips_with_tool_first() {
        let r = Reply {
            call: ToolCall::ShowPose {
                pose: "tree".into(),
            },
            say: "Tree pose now.".into(),
        };
        let j = r.to_json();
        assert!(j.starts_with("{\"tool\":\"show_pose\""), "{j}");
        let back: Reply = serde_json::from_str(&j).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn names_are_unique_and_parse_back() {
        for t in Tool::ALL {
            assert_eq!(Tool::from_name(t.name()), Some(t));
        }
        assert_eq!(Tool::from_name("show_the_pose"), None);
    }
}

//! What the tutor says when code decides the stage: the stage's own words
//! from the phrases, the model's answer to a question (checked, resampled,
//! replaced), answers about the robot and about last time from code.

use super::*;
use crate::voice::sentences::split;

impl Manager {
    /// One of a phrase's variants, turning with the session.
    pub(super) fn pick<'a>(&self, variants: &'a [String]) -> &'a str {
        if variants.is_empty() {
            return "";
        }
        &variants[self.turns % variants.len()]
    }

    /// The question for the slot still unknown, which the next answer is
    /// then filed under (profile's turn, or a chat's way back to it).
    fn ask_missing_slot(&mut self, p: &super::prompts::Phrases) -> String {
        let slot = self.wm.missing_slot().unwrap_or(Slot::Yoga);
        self.wm.asked = Some(slot);
        match slot {
            Slot::Sports => self.pick(&p.ask_sports),
            Slot::Yoga => self.pick(&p.ask_yoga),
        }
        .to_string()
    }

    pub(super) fn pose_display(&self, name: &str) -> String {
        self.poses
            .get(name)
            .map(|p| p.display.get(self.wm.language).to_string())
            .unwrap_or_else(|_| name.replace('_', " "))
    }

    /// The utterance for a decided call: the stage's own words, after the
    /// model's answer when the user asked something.
    pub(super) fn compose(
        &mut self,
        call: &ToolCall,
        answer: Option<&str>,
        intent: Intent,
        before: &Status,
    ) -> String {
        let lang = self.wm.language;
        let p = self.prompts.lang(lang).phrases.clone();
        let name = self.wm.user_name.clone().unwrap_or_default();
        let first_left = |m: &Self| {
            m.wm.poses_remaining
                .iter()
                .find(|x| Some(*x) != m.wm.current_pose.as_ref())
                .map(|x| m.pose_display(x))
                .unwrap_or_default()
        };
        let s = match call {
            ToolCall::Identify { name } => {
                let greet = if self.wm.known_user {
                    self.pick(&p.greet_known)
                } else {
                    self.pick(&p.greet_new)
                };
                let mut s = fill(greet, &[("name", name)]);
                if self.wm.known_user {
                    s.push(' ');
                    s.push_str(&p.back_plan);
                }
                s
            }
            ToolCall::Profile => {
                let q = self.ask_missing_slot(&p);
                if self.wm.profile_questions == 0 && self.wm.facts == Facts::default() {
                    q.to_string()
                } else {
                    format!("{} {q}", self.pick(&p.ack))
                }
            }
            ToolCall::Plan { level } => {
                let count = self.poses.level(*level).len().to_string();
                let pose = self
                    .poses
                    .level(*level)
                    .first()
                    .map(|x| x.display.get(lang).to_string())
                    .unwrap_or_default();
                fill(
                    self.pick(&p.plan),
                    &[
                        ("level", &level.to_string()),
                        ("count", &count),
                        ("pose", &pose),
                    ],
                )
            }
            ToolCall::ShowPose { pose } => {
                let d = self.pose_display(pose);
                let skipped = intent == Intent::Skip;
                let t = if skipped {
                    self.pick(&p.skip_pose)
                } else {
                    self.pick(&p.show_pose)
                };
                fill(t, &[("pose", &d)])
            }
            ToolCall::Feedback => {
                let early = matches!(intent, Intent::Stop)
                    || (matches!(before, Status::PoseInProgress | Status::TrainingStarted)
                        && !self.wm.poses_remaining.is_empty());
                if early {
                    self.pick(&p.stop_feedback).to_string()
                } else {
                    self.pick(&p.feedback).to_string()
                }
            }
            ToolCall::Goodbye => fill(self.pick(&p.goodbye), &[("name", &name)])
                .replace(" , ", " ")
                .replace(",  ", " "),
            ToolCall::Chat => {
                let back = match self.wm.status {
                    _ if !self.wm.greeted => {
                        if self.wm.user_name.is_none() && answer.is_none() {
                            return self.pick(&p.ask_name).to_string();
                        }
                        p.back_identify.clone()
                    }
                    Status::NotStarted => match stage::goal_tool(&self.wm) {
                        // The question asked on the way back is the one the
                        // next answer answers ("footy sundays" after "what
                        // sports do you do?"), as if profile had asked it.
                        Some(Tool::Profile) => self.ask_missing_slot(&p),
                        _ => p.back_plan.clone(),
                    },
                    Status::TrainingStarted if !self.wm.poses_remaining.is_empty() => {
                        fill(&p.back_pose, &[("pose", &first_left(self))])
                    }
                    Status::PoseInProgress => fill(
                        &p.back_holding,
                        &[(
                            "pose",
                            &self
                                .wm
                                .current_pose
                                .clone()
                                .map(|c| self.pose_display(&c))
                                .unwrap_or_default(),
                        )],
                    ),
                    Status::FeedbackAsked => p.back_feedback.clone(),
                    _ => p.back_feedback.clone(),
                };
                match answer {
                    Some(a) if !a.is_empty() => format!("{a} {back}"),
                    _ => format!("{} {back}", self.pick(&p.ack)),
                }
            }
        };
        // Never the same words twice running: the other variant, or a lead.
        if guard::repeats(&s, self.last_say.as_deref()) {
            self.turns += 1;
            return format!("{} {s}", self.pick(&p.ack));
        }
        s
    }

    /// The model's answer to a question, checked: no human life, in the
    /// session's language, not the last utterance again; sampled a second
    /// time warmer, then a phrase from prompts/ when both fail.
    pub(super) fn chat_words(
        &mut self,
        user_text: &str,
        call: &ToolCall,
    ) -> Result<String, ManagerError> {
        let lang = self.wm.language;
        let prefix = format!("{{\"tool\":\"{}\",\"say\":\"", call.tool());
        self.llm.push(&prefix)?;
        let mut best = None;
        for attempt in 0..2 {
            if attempt == 1 {
                // Back to the open reply, the prefix evaluated once more.
                let mut messages = vec![self.system_message()];
                messages.extend(self.history.iter().cloned());
                messages.push(self.turn_message(user_text, call.tool()));
                self.llm.start(&messages)?;
                self.llm.push(&prefix)?;
            }
            let opts = SampleOpts {
                max_tokens: self.cfg.say_tokens,
                temperature: self.cfg.temperature + 0.4 * attempt as f32,
                avoid: Some(user_text.to_string()),
                prefer: Vec::new(),
                // Only the first sentence is kept.
                one_sentence: self.cfg.answer_one_sentence,
            };
            let raw = self.llm.sample(
                &Grammar::text(self.cfg.max_say_chars, "\""),
                &opts,
                &mut |_| {},
            )?;
            let a = split(raw.trim_end_matches('"').trim(), usize::MAX)
                .into_iter()
                .next()
                .unwrap_or_default();
            // The greeting is code's job: an answer that opens with one lost
            // the thread ("Hello Anna!" to a question).
            let n = intent::normalise(&a);
            let greets = [
                " hello ",
                " hi ",
                " hey ",
                " ciao ",
                " salve ",
                " welcome ",
                " benvenut",
            ]
            .iter()
            .any(|g| n.starts_with(g));
            let a = a.trim_end_matches('?').trim().to_string();
            // "I'm sorry to hear that" to a question, "I can't assist with
            // that": the model's refusals and condolences answer nothing.
            let refuses = [
                " i'm sorry",
                " im sorry",
                " sorry",
                " i can't assist",
                " i cannot assist",
                " i can't help",
                " mi dispiace",
                " non posso aiutarti",
                " scusa",
            ]
            .iter()
            .any(|g| n.starts_with(g))
                || n.contains(" assist ");
            let ok = !a.is_empty()
                && !greets
                && !refuses
                && !guard::claims_human(&a)
                && guard::in_language(&a, lang)
                && !guard::repeats(&a, self.last_say.as_deref())
                && !a.contains('?');
            if ok {
                best = Some(ensure_stop(&a));
                break;
            }
            if guard::claims_human(&a) {
                best = Some(self.prompts.lang(lang).phrases.chat_robot.clone());
            }
        }
        Ok(best.unwrap_or_else(|| self.prompts.lang(lang).phrases.chat_unsure.clone()))
    }

    /// Questions about the robot itself (its name, age, whether it is a
    /// robot) get the truth from prompts/, never a model's invented life.
    pub(super) fn identity_answer(&self, user_text: &str) -> Option<String> {
        let n = intent::normalise(user_text);
        let p = &self.prompts.lang(self.wm.language).phrases;
        let any = |cues: &[&str]| cues.iter().any(|c| n.contains(c));
        if any(&[
            " your name ",
            " come ti chiami ",
            " il tuo nome ",
            " who are you ",
            " chi sei ",
        ]) {
            Some(p.chat_name.clone())
        } else if any(&[
            " how old ",
            " your age ",
            " quanti anni ",
            " are you a robot ",
            " are you human ",
            " are you real ",
            " sei un robot ",
            " sei umano ",
            " sei vero ",
            " sei una persona ",
            " do you have a family ",
            " hai una famiglia ",
            " are you married ",
            " sei sposat",
        ]) {
            Some(p.chat_robot.clone())
        } else {
            None
        }
    }

    /// A returning user asks about an earlier session: the answer comes from
    /// what memory recalled, not from the model (the 0.5B said it had no
    /// information while the recollection sat in its prompt).
    pub(super) fn memory_answer(&self, user_text: &str) -> Option<String> {
        let n = intent::normalise(user_text);
        let cue = [
            " last time ",
            " last session ",
            " previous session ",
            " remember ",
            " did i do ",
            " last week ",
            " l'ultima volta ",
            " ultima volta ",
            " scorsa volta ",
            " la volta scorsa ",
            " ricordi ",
            " ti ricordi ",
            " sessione precedente ",
            " ultima sessione ",
            " com'ero andato ",
            " com'era andata ",
            " l'altra volta ",
        ]
        .iter()
        .any(|c| n.contains(c));
        if !cue {
            return None;
        }
        let p = &self.prompts.lang(self.wm.language).phrases;
        let Some(r) = &self.recollection else {
            return Some(p.memory_none.clone());
        };
        let field = |k: &str| {
            r.facts.lines().find_map(|l| {
                let (key, v) = l.split_once(':')?;
                (key.trim().eq_ignore_ascii_case(k)
                    && !crate::memory::dataset::summary::is_none(v.trim()))
                .then(|| v.trim().to_string())
            })
        };
        let mut s = String::new();
        if let Some(done) = field("Poses done") {
            let level = r.level.map(|l| l.to_string()).unwrap_or_else(|| "1".into());
            let done = done
                .split(',')
                .map(|x| self.pose_display(x.trim()))
                .collect::<Vec<_>>()
                .join(", ");
            s.push_str(&fill(&p.memory_last, &[("level", &level), ("done", &done)]));
        }
        if let Some(failed) = field("Poses failed") {
            let failed = failed
                .split(',')
                .map(|x| self.pose_display(x.trim()))
                .collect::<Vec<_>>()
                .join(", ");
            s.push(' ');
            s.push_str(&fill(&p.memory_failed, &[("failed", &failed)]));
        }
        if let Some(d) = field("Difficulties") {
            s.push(' ');
            s.push_str(&fill(&p.memory_difficulties, &[("difficulties", &d)]));
        }
        let s = s.trim().to_string();
        Some(if s.is_empty() {
            p.memory_none.clone()
        } else {
            s
        })
    }
}

/// A sentence that ends with a stop, so the stage's words can follow.
fn ensure_stop(text: &str) -> String {
    let t = text.trim_end_matches([',', ';', ':', ' ']);
    if t.ends_with(['.', '!']) {
        t.to_string()
    } else {
        format!("{t}.")
    }
}

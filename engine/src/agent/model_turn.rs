//! The earlier design, kept as the reference (`--stages model`): the model
//! picks the stage among the legal tools, then writes the words.

use super::*;
use crate::voice::sentences::Splitter;

impl Manager {
    pub(super) fn turn_message_model(
        &self,
        user_text: &str,
        legal: &[Tool],
        refusals: &[String],
    ) -> Message {
        let p = &self.prompts.lang(self.wm.language).phrases;
        let mut s = format!("[{}]\n", self.wm.render(stage::goal_tool(&self.wm)));
        if let Some(goal) = stage::goal_tool(&self.wm) {
            let text = self.stage_text(goal);
            for l in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
                s.push_str(l);
                s.push('\n');
            }
        }
        for r in refusals {
            s.push_str(&fill(&p.refused, &[("reason", r)]));
            s.push('\n');
        }
        let names: Vec<&str> = legal.iter().map(|t| t.name()).collect();
        s.push_str(&format!("{}: {}\n", p.allowed, names.join(", ")));
        s.push_str(&format!(
            "{}: \"{}\"",
            p.user_says,
            user_text.replace('"', "'")
        ));
        Message::new(Role::User, s)
    }

    /// The design before stages were decided by code: the model picks the
    /// tool among the legal ones (`--stages model`, the reference in
    /// `tutor eval dialogues`).
    pub(super) fn turn_model(
        &mut self,
        user_text: &str,
        forced: Option<Tool>,
        on_say: &mut dyn FnMut(&str),
    ) -> Result<Result<TurnResult, stage::Refusal>, ManagerError> {
        self.open_turn(user_text)?;
        let t0 = Instant::now();
        let mut legal = match forced {
            Some(t) => vec![t],
            None => stage::legal_tools(&self.wm),
        };
        let mut refusals: Vec<String> = Vec::new();
        let mut evaluated = 0;
        let mut chosen: Option<(ToolCall, PromptStats)> = None;
        // The message of the last attempt is the one the history keeps.
        let mut sent = None;
        for _attempt in 0..2 {
            if legal.is_empty() {
                break;
            }
            let message = self.turn_message_model(user_text, &legal, &refusals);
            let mut messages = vec![self.system_message()];
            messages.extend(self.history.iter().cloned());
            messages.push(message.clone());
            sent = Some(message);
            let stats = self.llm.start(&messages)?;
            evaluated += stats.evaluated;
            let call = self.choose_call(&legal)?;
            match stage::check(&self.wm, &call, user_text) {
                Ok(()) => {
                    chosen = Some((call, stats));
                    break;
                }
                Err(r) if forced.is_some() => return Ok(Err(r)),
                Err(r) => {
                    tracing::info!(refusal = %r, "tool call refused");
                    legal.retain(|t| *t != call.tool());
                    refusals.push(r.to_string());
                }
            }
        }
        let lang = self.wm.language;
        let mut first_sentence_ms = None;
        let (call, stats, say) = match chosen {
            Some((call, stats)) => {
                let mut cut = Splitter::new(usize::MAX);
                let say_raw = {
                    let mut sink = |piece: &str| {
                        if first_sentence_ms.is_none() && !cut.push(piece).is_empty() {
                            first_sentence_ms = Some(t0.elapsed().as_secs_f64() * 1000.0);
                        }
                        on_say(piece);
                    };
                    let opts = SampleOpts {
                        max_tokens: self.cfg.say_tokens,
                        temperature: self.cfg.temperature,
                        avoid: Some(user_text.to_string()),
                        prefer: Vec::new(),
                        one_sentence: false,
                    };
                    self.llm.sample(
                        &Grammar::text(self.cfg.max_say_chars, "\""),
                        &opts,
                        &mut sink,
                    )?
                };
                (
                    call,
                    stats,
                    say_raw.trim_end_matches('"').trim().to_string(),
                )
            }
            None => {
                // Every attempt was refused: a safe, always-legal reply from code.
                let say = self.prompts.lang(lang).phrases.fallback.clone();
                on_say(&say);
                (
                    ToolCall::Chat,
                    PromptStats {
                        total: 0,
                        evaluated: 0,
                    },
                    say,
                )
            }
        };
        let latency_ms = t0.elapsed().as_secs_f64() * 1000.0;
        let first_sentence_ms = first_sentence_ms.or(Some(latency_ms));
        let reply = Reply { call, say };
        let effect = self.apply(&reply.call)?;
        // The turn message goes into the history exactly as it was sent, so the
        // next prompt shares the cached prefix up to this reply.
        // Chat is legal in every open state, so the loop ran at least once.
        self.record(sent.expect("at least one attempt"), user_text, &reply);
        Ok(Ok(TurnResult {
            reply,
            legal: stage::legal_tools(&self.wm),
            refusals,
            prompt: PromptStats {
                total: stats.total,
                evaluated,
            },
            intent: Intent::Answer,
            latency_ms,
            first_sentence_ms,
            effect,
        }))
    }

    /// Sample the tool and its arguments on the open reply.
    pub(super) fn choose_call(&mut self, legal: &[Tool]) -> Result<ToolCall, ManagerError> {
        let llm = self.llm.as_mut();
        llm.push("{\"tool\":\"")?;
        let names: Vec<&str> = legal.iter().map(|t| t.name()).collect();
        let mut opts = SampleOpts::greedy(8);
        if let Some(goal) = stage::goal_tool(&self.wm).filter(|g| legal.contains(g)) {
            opts.prefer
                .push((goal.name().to_string(), self.cfg.goal_bias));
        }
        let picked = llm.sample(&Grammar::one_of(&names, "\""), &opts, &mut |_| {})?;
        let tool = Tool::from_name(picked.trim_end_matches('"'))
            .ok_or_else(|| LlmError::Backend(format!("model chose {picked:?}, not a tool")))?;
        let call = match tool {
            Tool::Identify => match &self.wm.user_name {
                Some(n) => {
                    llm.push(&format!(",\"name\":\"{}\",\"say\":\"", n.replace('"', "")))?;
                    ToolCall::Identify { name: n.clone() }
                }
                None => {
                    llm.push(",\"name\":\"")?;
                    let n = llm.sample(
                        &Grammar::name(30, "\""),
                        &SampleOpts::greedy(12),
                        &mut |_| {},
                    )?;
                    llm.push(",\"say\":\"")?;
                    ToolCall::Identify {
                        name: n.trim_end_matches('"').trim().to_string(),
                    }
                }
            },
            Tool::Plan => {
                llm.push(",\"level\":")?;
                // A returning user's plan starts from the level memory holds.
                let mut opts = SampleOpts::greedy(4);
                if let Some(l) = self.recollection.as_ref().and_then(|r| r.level) {
                    opts.prefer.push((l.to_string(), 2.0));
                }
                let l = llm.sample(&Grammar::one_of(&["1", "2", "3"], ","), &opts, &mut |_| {})?;
                llm.push("\"say\":\"")?;
                ToolCall::Plan {
                    level: l.trim_end_matches(',').parse().unwrap_or(0),
                }
            }
            Tool::ShowPose => {
                llm.push(",\"pose\":\"")?;
                let left: Vec<&str> = self.wm.poses_remaining.iter().map(String::as_str).collect();
                let p = llm.sample(
                    &Grammar::one_of(&left, "\""),
                    &SampleOpts::greedy(12),
                    &mut |_| {},
                )?;
                llm.push(",\"say\":\"")?;
                ToolCall::ShowPose {
                    pose: p.trim_end_matches('"').to_string(),
                }
            }
            other => {
                llm.push(",\"say\":\"")?;
                match other {
                    Tool::Profile => ToolCall::Profile,
                    Tool::Chat => ToolCall::Chat,
                    Tool::Feedback => ToolCall::Feedback,
                    _ => ToolCall::Goodbye,
                }
            }
        };
        Ok(call)
    }
}

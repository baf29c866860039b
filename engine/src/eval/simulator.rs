//! The user simulator: a second LLM conversation that impersonates a bio and
//! answers the tutor, and the pose outcomes it draws from the bio's success
//! probability (seeded), turned into keypoint frames that pass or fail in the
//! real trainer.

use super::bio::{Bio, Trait};
use super::rng::Rng;
use crate::agent::tools::Tool;
use crate::lang::Lang;
use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};
use crate::trainer::synth::SynthSpec;
use crate::trainer::{PoseSpec, TrainerConfig};
use std::collections::BTreeMap;

const PROMPT_EN: &str = include_str!("../../../prompts/eval/user_en.md");
const PROMPT_IT: &str = include_str!("../../../prompts/eval/user_it.md");

/// Chance of holding a pose, relative to the bio's, per level (harder poses fail more).
pub const LEVEL_FACTOR: [f64; 3] = [1.0, 0.85, 0.7];

/// How the personality shows in speech, from the Big Five.
fn style(bio: &Bio) -> String {
    let p = &bio.personality;
    let mut s = Vec::new();
    s.push(match p.extraversion {
        Trait::High => "talkative and warm",
        Trait::Moderate => "friendly",
        Trait::Low => "quiet, brief answers",
    });
    if p.neuroticism == Trait::High {
        s.push("a little anxious about doing well");
    }
    if p.openness == Trait::High {
        s.push("curious");
    }
    if p.agreeableness == Trait::Low {
        s.push("a bit blunt");
    }
    if p.conscientiousness == Trait::High {
        s.push("focused on doing things right");
    }
    s.join(", ")
}

/// One drawn pose attempt.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PoseDraw {
    pub pose: String,
    pub success: bool,
    pub joint: String,
    pub probability: f64,
}

pub struct UserSimulator<'a> {
    llm: &'a mut dyn LanguageModel,
    bio: Bio,
    system: String,
    /// The scene so far, as "Robot: ..." and "Name: ..." lines.
    lines: Vec<String>,
    /// Bio facts told so far.
    told: usize,
    /// Pose results already reacted to.
    reacted: usize,
    /// For a direction that carries facts: words the line must contain, and
    /// the opening forced on a second try when the first left them out.
    pending: Option<(Vec<String>, String)>,
    last_line: String,
    /// Lines where the fact's opening words had to be forced.
    pub forced_facts: usize,
    rng: Rng,
    temperature: f32,
    pub draws: Vec<PoseDraw>,
}

impl<'a> UserSimulator<'a> {
    pub fn new(llm: &'a mut dyn LanguageModel, bio: Bio, seed: u64) -> Self {
        let template = match bio.language {
            Lang::En => PROMPT_EN,
            Lang::It => PROMPT_IT,
        };
        let system = template
            .replace("{first}", bio.first_name())
            .replace("{bio}", &bio.render())
            .replace("{style}", &style(&bio));
        let rng = Rng::derive(seed, &bio.name);
        Self {
            llm,
            bio,
            system,
            lines: Vec::new(),
            told: 0,
            reacted: 0,
            pending: None,
            last_line: String::new(),
            forced_facts: 0,
            rng,
            temperature: 0.7,
            draws: Vec::new(),
        }
    }

    pub fn bio(&self) -> &Bio {
        &self.bio
    }

    /// The facts this person has told so far, by summary field (keys of
    /// [`crate::memory::dataset::summary::FIELDS`]), as a dialogue's
    /// `meta.facts` states them: the truth a summary is scored against. Each
    /// told line was checked to hold its fact's words (forced otherwise), so
    /// a fact counted here was said. The job has no field: a summary that
    /// files it anywhere writes something nobody stated there.
    pub fn stated(&self) -> BTreeMap<String, Vec<String>> {
        let it = self.bio.language == Lang::It;
        let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
        let told = self.told.min(4);
        if told >= 1 {
            let sports = if self.bio.sports.is_empty() {
                vec![if it { "nessuno" } else { "none" }.to_string()]
            } else {
                // The names: a line is checked to hold them, not the
                // frequency, so a frequency may never have been said.
                self.bio.sports.iter().map(|s| s.name.clone()).collect()
            };
            out.insert("current_sports".into(), sports);
        }
        if told >= 2 && !self.bio.interests.is_empty() {
            out.insert("hobbies".into(), self.bio.interests.clone());
        }
        if told >= 4 {
            out.insert(
                "yoga_experience".into(),
                vec![if it { "mai" } else { "never" }.to_string()],
            );
        }
        out
    }

    /// What this person would say now, as a stage direction for the writer:
    /// the stage the tutor is in says what it asked, and the person answers it
    /// with a fact from the bio not yet told, or their real pose results.
    fn direction(&mut self, stage: Option<Tool>) -> String {
        let it = self.bio.language == Lang::It;
        let first = self.bio.first_name().to_string();
        match stage {
            None if it => format!("{first} saluta il robot e dice il proprio nome."),
            None => format!("{first} greets the robot and says their first name."),
            Some(Tool::Profile) | Some(Tool::Identify) => {
                let facts = self.facts();
                let i = self.told.min(facts.len() - 1);
                self.told += 1;
                let (fact, must, seed) = facts[i].clone();
                self.pending = Some((must, seed));
                if it {
                    format!("{first} risponde al robot e gli racconta: {fact}.")
                } else {
                    format!("{first} answers the robot and tells it: {fact}.")
                }
            }
            Some(Tool::ShowPose) | Some(Tool::Chat) if self.draws.len() > self.reacted => {
                self.reacted = self.draws.len();
                let d = self.draws.last().expect("a draw");
                let pose = d.pose.replace('_', " ");
                match (it, d.success) {
                    (true, true) => {
                        format!("{first} ha appena tenuto la posizione {pose} e reagisce.")
                    }
                    (true, false) => {
                        format!("{first} non è riuscito a tenere la posizione {pose} e reagisce.")
                    }
                    (false, true) => format!("{first} just held the {pose} pose and reacts."),
                    (false, false) => format!("{first} could not hold the {pose} pose and reacts."),
                }
            }
            Some(Tool::Plan) | Some(Tool::ShowPose) if it => {
                format!("{first} dice che è pronto a provare.")
            }
            Some(Tool::Plan) | Some(Tool::ShowPose) => {
                format!("{first} says they are ready to try.")
            }
            Some(Tool::Feedback) => {
                let (done, hard) = self.results();
                let poses: Vec<String> = self
                    .draws
                    .iter()
                    .map(|d| d.pose.replace('_', " "))
                    .collect();
                let seed = if it {
                    format!("Sono riuscito in {done}")
                } else {
                    format!("I managed {done}")
                };
                self.pending = Some((poses, seed));
                if it {
                    format!("{first} dà un parere sincero sulla lezione: è riuscito in {done}; ha trovato difficile {hard}.")
                } else {
                    format!("{first} gives honest feedback on the session: they managed {done}; they found {hard} hard.")
                }
            }
            Some(Tool::Goodbye) if it => format!("{first} saluta e ringrazia."),
            Some(Tool::Goodbye) => format!("{first} says goodbye and thanks the robot."),
            Some(Tool::Chat) if it => format!("{first} risponde brevemente al robot."),
            Some(Tool::Chat) => format!("{first} answers the robot briefly."),
        }
    }

    /// The bio's facts in the order a person tells them when asked about
    /// themselves: (the direction's words, words the line must contain, the
    /// opening words forced when a line left the fact out).
    fn facts(&self) -> Vec<(String, Vec<String>, String)> {
        let it = self.bio.language == Lang::It;
        let b = &self.bio;
        let mut f = Vec::new();
        if b.sports.is_empty() {
            f.push(if it {
                (
                    "non fa nessuno sport".to_string(),
                    vec!["sport".into()],
                    "Non faccio sport".to_string(),
                )
            } else {
                (
                    "they do no sport".to_string(),
                    vec!["sport".into()],
                    "I don't do any sport".to_string(),
                )
            });
        } else {
            let s: Vec<String> = b
                .sports
                .iter()
                .map(|s| format!("{} {}", s.name, s.frequency))
                .collect();
            let must = b.sports.iter().map(|s| s.name.clone()).collect();
            f.push(if it {
                (
                    format!("fa sport: {}", s.join(", ")),
                    must,
                    format!("Faccio {}", s.join(" e ")),
                )
            } else {
                (
                    format!("they practise {}", s.join(" and ")),
                    must,
                    format!("I practise {}", s.join(" and ")),
                )
            });
        }
        let i = b.interests.join(", ");
        f.push(if it {
            (
                format!("i suoi interessi sono {i}"),
                b.interests.clone(),
                format!("Mi piacciono {i}"),
            )
        } else {
            (
                format!("their interests are {i}"),
                b.interests.clone(),
                format!("I love {i}"),
            )
        });
        f.push(if it {
            (
                format!("lavora come {}", b.job),
                vec![b.job.clone()],
                format!("Lavoro come {}", b.job),
            )
        } else {
            (
                format!("they work as a {}", b.job),
                vec![b.job.clone()],
                format!("I work as a {}", b.job),
            )
        });
        f.push(if it {
            (
                "non ha mai fatto yoga prima".to_string(),
                vec!["yoga".into()],
                "Non ho mai fatto yoga".to_string(),
            )
        } else {
            (
                "they have never done yoga before".to_string(),
                vec!["yoga".into()],
                "I have never done yoga".to_string(),
            )
        });
        f
    }

    fn results(&self) -> (String, String) {
        let it = self.bio.language == Lang::It;
        let names = |ok: bool| {
            let v: Vec<String> = self
                .draws
                .iter()
                .filter(|d| d.success == ok)
                .map(|d| d.pose.replace('_', " "))
                .collect();
            if v.is_empty() {
                (if it { "nessuna posizione" } else { "no pose" }).to_string()
            } else {
                v.join(", ")
            }
        };
        (names(true), names(false))
    }

    fn line(
        &mut self,
        ask: &str,
        first: &str,
        prefix: &str,
        avoid: &str,
    ) -> Result<String, LlmError> {
        self.llm.start(&[
            Message::new(Role::System, self.system.clone()),
            Message::new(Role::User, ask.to_string()),
        ])?;
        self.llm.push(&format!("{{\"{first}\": \"{prefix}"))?;
        let opts = SampleOpts {
            max_tokens: 40,
            temperature: self.temperature,
            avoid: (!avoid.trim().is_empty()).then(|| avoid.to_string()),
            prefer: Vec::new(),
            one_sentence: false,
        };
        let raw = self
            .llm
            .sample(&Grammar::text(200, "\"}"), &opts, &mut |_| {})?;
        let text = format!("{prefix}{}", raw.trim_end_matches("\"}"))
            .trim()
            .to_string();
        Ok(if text.is_empty() {
            "Okay.".into()
        } else {
            text
        })
    }

    /// The user's next words, given what the tutor said since the last ones and
    /// the stage of its last turn. The model writes the line as a screenwriter
    /// (small chat models asked to *be* a user answer as an assistant); the
    /// opening's greeting and first name are forced, so that the study measures
    /// the tutor and not whether the simulator remembers to introduce itself.
    pub fn reply(
        &mut self,
        tutor_said: &[String],
        stage: Option<Tool>,
    ) -> Result<String, LlmError> {
        let opening = self.lines.is_empty();
        let it = self.bio.language == Lang::It;
        let first = self.bio.first_name().to_string();
        let n = tutor_said.len();
        // Corrections pile up during a pose: the last words are what a person answers.
        let heard = tutor_said[n.saturating_sub(3)..].join(" ");
        if !heard.is_empty() {
            self.lines.push(format!("Robot: {heard}"));
        }
        let direction = self.direction(if opening { None } else { stage });
        let keep = self.lines.len().saturating_sub(8);
        let scene = self.lines[keep..].join("\n");
        let ask = if it {
            format!("Scena finora:\n{}\n\n{direction}\nScrivi la prossima battuta di {first}: una o due frasi brevi, in prima persona, in italiano.", if scene.is_empty() { "(inizio)".to_string() } else { scene })
        } else {
            format!("Scene so far:\n{}\n\n{direction}\nWrite {first}'s next line: one or two short sentences, in the first person, in English.", if scene.is_empty() { "(start)".to_string() } else { scene })
        };
        let opening_words = if opening {
            if it {
                format!("Ciao, sono {first}")
            } else {
                format!("Hi, I'm {first}")
            }
        } else {
            String::new()
        };
        let avoid = format!("{heard} {}", self.last_line);
        let mut text = self.line(&ask, &first, &opening_words, &avoid)?;
        // A small model often drifts off the fact it was asked to tell: check,
        // and on a second try force the fact's opening words.
        if let Some((must, seed)) = self.pending.take() {
            let lower = text.to_lowercase();
            if !must.is_empty() && !must.iter().any(|m| lower.contains(&m.to_lowercase())) {
                text = self.line(&ask, &first, &seed, &avoid)?;
                self.forced_facts += 1;
            }
        }
        self.last_line = text.clone();
        self.lines.push(format!("{first}: {text}"));
        Ok(text)
    }

    /// Draw whether this attempt at `pose` succeeds and which joint goes wrong,
    /// and make frames that show it: the error is corrected after a few seconds
    /// and the pose held (success), or never corrected until the time limit.
    pub fn attempt(&mut self, pose: &PoseSpec, trainer: &TrainerConfig) -> SynthSpec {
        let lvl = (pose.level.clamp(1, 3) - 1) as usize;
        let p = (self.bio.yoga_success * LEVEL_FACTOR[lvl]).clamp(0.0, 1.0);
        let success = self.rng.f64() < p;
        let joints: Vec<&String> = pose.targets.keys().collect();
        let joint = joints[self.rng.range(0, joints.len())].clone();
        let error = 40.0 + 20.0 * self.rng.f64();
        let seed = self.rng.next_u64();
        self.draws.push(PoseDraw {
            pose: pose.name.clone(),
            success,
            joint: joint.clone(),
            probability: p,
        });
        let (seconds, fix_after_s) = if success {
            let fix = 2.0 + (self.rng.f64() * 8.0).round();
            (fix + trainer.hold_s + 4.0, Some(fix))
        } else {
            (trainer.time_limit_s + 2.0, None)
        };
        SynthSpec {
            pose: None,
            seconds,
            fps: 2.0,
            errors: BTreeMap::from([(joint, error)]),
            fix_after_s,
            hidden: Vec::new(),
            noise_deg: 3.0,
            seed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::bio::tests::sample;
    use crate::testing::FakeLlm;
    use crate::trainer::PoseLibrary;

    #[test]
    fn opening_names_the_user_and_directions_carry_the_bio() {
        let mut llm = FakeLlm::new(vec![
            serde_json::json!(". Nice to meet you!"),
            serde_json::json!("I go cycling on weekends."),
            serde_json::json!("Yes, so?"),
            serde_json::json!(" and science fiction."),
        ]);
        {
            let mut sim = UserSimulator::new(&mut llm, sample(), 3);
            let first = sim.reply(&[], None).unwrap();
            assert!(first.starts_with("Hi, I'm Alex"), "{first}");
            let second = sim
                .reply(&["Do you do any sport?".into()], Some(Tool::Profile))
                .unwrap();
            assert_eq!(second, "I go cycling on weekends.");
            // A line that leaves out the fact it was to tell is tried again
            // with the fact's opening words forced.
            let third = sim
                .reply(&["And hobbies?".into()], Some(Tool::Profile))
                .unwrap();
            assert_eq!(
                third,
                "I love photography, science fiction and science fiction."
            );
            assert_eq!(sim.forced_facts, 1);
        }
        let ask = &llm.prompts[1][1].content;
        assert!(ask.contains("Robot: Do you do any sport?"), "{ask}");
        assert!(ask.contains("they practise cycling on weekends"), "{ask}");
        assert!(
            ask.contains("Alex: Hi, I'm Alex. Nice to meet you!"),
            "{ask}"
        );
    }

    #[test]
    fn draws_are_seeded_and_vary() {
        let lib = PoseLibrary::embedded();
        let tree = lib.get("tree").unwrap().clone();
        let cfg = TrainerConfig::default();
        let run = |seed| {
            let mut llm = FakeLlm::new(vec![]);
            let mut sim = UserSimulator::new(&mut llm, sample(), seed);
            (0..20)
                .map(|_| sim.attempt(&tree, &cfg).fix_after_s.is_some())
                .collect::<Vec<bool>>()
        };
        let a = run(3);
        assert_eq!(a, run(3), "same seed, same outcomes");
        assert_ne!(a, run(4));
        assert!(a.iter().any(|s| *s) && a.iter().any(|s| !*s), "{a:?}");
    }
}

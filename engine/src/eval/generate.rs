//! `tutor eval users`: more synthetic users from the LLM, in the paper's
//! template, one field at a time under grammars. Age and language are drawn
//! from the seeded generator (the paper asked for an age distribution); the
//! rest is the model's. Every bio is validated and names must be new.

use super::bio::{duplicates, Bio, Personality, Sport, Trait};
use super::rng::Rng;
use crate::lang::Lang;
use crate::llm::{Grammar, LanguageModel, LlmError, Message, Role, SampleOpts};

const BIO_PROMPT: &str = include_str!("../../../prompts/eval/bio.md");

#[derive(Debug, thiserror::Error)]
pub enum GenerateError {
    #[error(transparent)]
    Llm(#[from] LlmError),
    #[error("could not make a valid new bio after {tries} tries; last problem: {last}")]
    GaveUp { tries: usize, last: String },
}

/// Ages 18..75, weighted towards working age, as the study population.
fn draw_age(rng: &mut Rng) -> u32 {
    let bands = [(18, 25, 2), (25, 40, 4), (40, 55, 3), (55, 75, 2)];
    let total: u32 = bands.iter().map(|b| b.2).sum();
    let mut pick = rng.range(0, total as usize) as u32;
    for (lo, hi, w) in bands {
        if pick < w {
            return lo + rng.range(0, (hi - lo) as usize) as u32;
        }
        pick -= w;
    }
    30
}

fn split_items(s: &str) -> Vec<String> {
    s.split([',', ';'])
        .flat_map(|p| p.split(" and "))
        .map(|p| p.trim().trim_end_matches('.').to_lowercase())
        .filter(|p| !p.is_empty() && !crate::memory::dataset::summary::is_none(p))
        .collect()
}

fn sample_text(llm: &mut dyn LanguageModel, max: usize, temp: f32) -> Result<String, LlmError> {
    let opts = SampleOpts {
        max_tokens: (max / 3) as u32 + 4,
        temperature: temp,
        ..Default::default()
    };
    let raw = llm.sample(&Grammar::text(max, "\""), &opts, &mut |_| {})?;
    Ok(raw.trim_end_matches('"').trim().to_string())
}

/// One bio from the model; `existing` are the names it must not repeat.
pub fn one(
    llm: &mut dyn LanguageModel,
    rng: &mut Rng,
    existing: &[Bio],
) -> Result<Bio, GenerateError> {
    let age = draw_age(rng);
    let language = if rng.f64() < 0.2 { Lang::It } else { Lang::En };
    let taken: Vec<&str> = existing.iter().map(|b| b.name.as_str()).collect();
    let mut last = String::new();
    for _ in 0..4 {
        let user = format!(
            "People already written: {}.\nWrite a new person, aged {age}{}.",
            if taken.is_empty() {
                "none".to_string()
            } else {
                taken.join(", ")
            },
            if language == Lang::It {
                ", who lives in Italy and has an Italian name"
            } else {
                ""
            }
        );
        llm.start(&[
            Message::new(Role::System, BIO_PROMPT.trim().to_string()),
            Message::new(Role::User, user),
        ])?;
        let temp = 0.9;
        llm.push("{\"name\":\"")?;
        let opts = SampleOpts {
            max_tokens: 12,
            temperature: temp,
            ..Default::default()
        };
        let name = llm.sample(&Grammar::name(40, "\""), &opts, &mut |_| {})?;
        let name = name.trim_end_matches('"').trim().to_string();
        llm.push(&format!(",\"age\":{age},\"interests\":\""))?;
        let interests = split_items(&sample_text(llm, 80, temp)?);
        llm.push(",\"sport\":\"")?;
        let sport = sample_text(llm, 30, temp)?;
        let mut sports = Vec::new();
        for s in split_items(&sport).into_iter().take(2) {
            llm.push(&format!(",\"how_often_{}\":\"", sports.len() + 1))?;
            let frequency = sample_text(llm, 30, temp)?;
            sports.push(Sport { name: s, frequency });
        }
        llm.push(",\"job\":\"")?;
        let job = sample_text(llm, 40, temp)?.to_lowercase();
        let mut traits = Vec::new();
        for t in [
            "openness",
            "conscientiousness",
            "extraversion",
            "agreeableness",
            "neuroticism",
        ] {
            llm.push(&format!(",\"{t}\":\""))?;
            let v = llm.sample(
                &Grammar::one_of(&["low", "moderate", "high"], "\""),
                &opts,
                &mut |_| {},
            )?;
            traits.push(match v.trim_end_matches('"') {
                "low" => Trait::Low,
                "high" => Trait::High,
                _ => Trait::Moderate,
            });
        }
        llm.push(",\"yoga_success_percent\":")?;
        let pct = llm.sample(
            &Grammar {
                gbnf: "root ::= [1-9] [0-9] \"}\"\n".into(),
                end: "}".into(),
            },
            &opts,
            &mut |_| {},
        )?;
        let yoga_success = pct
            .trim_end_matches('}')
            .trim()
            .parse::<f64>()
            .unwrap_or(50.0)
            / 100.0;
        let bio = Bio {
            name,
            age,
            language,
            interests,
            sports,
            job,
            personality: Personality {
                openness: traits[0],
                conscientiousness: traits[1],
                extraversion: traits[2],
                agreeableness: traits[3],
                neuroticism: traits[4],
            },
            yoga_success,
        };
        if let Err(problems) = bio.check() {
            last = problems.join("; ");
            continue;
        }
        let mut all = existing.to_vec();
        all.push(bio.clone());
        if let Some(d) = duplicates(&all) {
            last = d;
            continue;
        }
        return Ok(bio);
    }
    Err(GenerateError::GaveUp { tries: 4, last })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::FakeLlm;
    use serde_json::json;

    fn reply(name: &str) -> serde_json::Value {
        json!({"name": name, "interests": "chess and gardening", "sport": "running",
            "how_often_1": "twice a week", "job": "Baker", "openness": "high",
            "conscientiousness": "low", "extraversion": "moderate", "agreeableness": "high",
            "neuroticism": "low", "yoga_success_percent": "72"})
    }

    #[test]
    fn a_generated_bio_is_validated_and_new() {
        let mut llm = FakeLlm::new([reply("Alex Novak"), reply("Alex Berg"), reply("Rita Berg")]);
        let existing = vec![crate::eval::bio::tests::sample()];
        let mut rng = Rng::new(1);
        let b = one(&mut llm, &mut rng, &existing).unwrap();
        // The first two repeat a name or a first name and are refused.
        assert_eq!(b.name, "Rita Berg");
        assert_eq!(b.interests, vec!["chess", "gardening"]);
        assert_eq!(b.sports[0].frequency, "twice a week");
        assert_eq!(b.job, "baker");
        assert!((b.yoga_success - 0.72).abs() < 1e-9);
        assert!((18..75).contains(&b.age));
        let mut bad = FakeLlm::new((0..4).map(|_| reply("Solo")));
        let e = one(&mut bad, &mut rng, &[]).unwrap_err().to_string();
        assert!(e.contains("first name and a surname"), "{e}");
    }
}

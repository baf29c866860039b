//! Synthetic users in the paper's bio template: name, age, interests, sport
//! and how often, job, Big Five traits, probability of yoga success, plus the
//! language they speak. One TOML file per user in `data/users/`.

use crate::lang::Lang;
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Trait {
    Low,
    Moderate,
    High,
}

impl Trait {
    pub fn as_str(self) -> &'static str {
        match self {
            Trait::Low => "low",
            Trait::Moderate => "moderate",
            Trait::High => "high",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Personality {
    pub openness: Trait,
    pub conscientiousness: Trait,
    pub extraversion: Trait,
    pub agreeableness: Trait,
    pub neuroticism: Trait,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sport {
    pub name: String,
    /// How often, in words: "three times a week", "on weekends".
    pub frequency: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bio {
    /// First name and surname; the first name is what the user says to the tutor.
    pub name: String,
    pub age: u32,
    pub language: Lang,
    pub interests: Vec<String>,
    /// Sports practised now; empty for someone who does none.
    #[serde(default)]
    pub sports: Vec<Sport>,
    pub job: String,
    pub personality: Personality,
    /// Probability of completing a pose, 0..=1.
    pub yoga_success: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum BioError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

impl Bio {
    pub fn first_name(&self) -> &str {
        self.name.split_whitespace().next().unwrap_or(&self.name)
    }

    /// Range and presence checks; `Err` lists every problem found.
    pub fn check(&self) -> Result<(), Vec<String>> {
        let mut bad = Vec::new();
        let words = self.name.split_whitespace().count();
        if words < 2
            || !self
                .name
                .chars()
                .all(|c| c.is_alphabetic() || " '-".contains(c))
        {
            bad.push(format!(
                "name {:?}: expected a first name and a surname in letters",
                self.name
            ));
        }
        if !(16..=90).contains(&self.age) {
            bad.push(format!("age {}: expected 16..=90", self.age));
        }
        if self.interests.is_empty() || self.interests.len() > 5 {
            bad.push(format!(
                "interests: expected 1 to 5, got {}",
                self.interests.len()
            ));
        }
        for (what, v) in self
            .interests
            .iter()
            .map(|i| ("interest", i))
            .chain(self.sports.iter().map(|s| ("sport", &s.name)))
            .chain(
                self.sports
                    .iter()
                    .map(|s| ("sport frequency", &s.frequency)),
            )
            .chain(std::iter::once(("job", &self.job)))
        {
            if v.trim().is_empty() || v.len() > 60 {
                bad.push(format!("{what} {v:?}: expected 1 to 60 characters"));
            }
        }
        if self.sports.len() > 3 {
            bad.push(format!("sports: at most 3, got {}", self.sports.len()));
        }
        if !(0.0..=1.0).contains(&self.yoga_success) || self.yoga_success.is_nan() {
            bad.push(format!(
                "yoga_success {}: expected a probability 0..=1",
                self.yoga_success
            ));
        }
        if bad.is_empty() {
            Ok(())
        } else {
            Err(bad)
        }
    }

    pub fn parse(path: &Path, text: &str) -> Result<Bio, BioError> {
        let bio: Bio = toml::from_str(text).map_err(|e| BioError::Invalid {
            path: path.into(),
            message: e.to_string(),
        })?;
        bio.check().map_err(|m| BioError::Invalid {
            path: path.into(),
            message: m.join("; "),
        })?;
        Ok(bio)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a bio serialises")
    }

    /// A file name for the bio: `alex_novak.toml`.
    pub fn file_name(&self) -> String {
        let slug: String = self
            .name
            .to_lowercase()
            .chars()
            .map(|c| if c.is_alphanumeric() { c } else { '_' })
            .collect();
        format!("{slug}.toml")
    }

    /// The bio in the paper's template, for the simulator's and generator's prompts.
    pub fn render(&self) -> String {
        let sports = if self.sports.is_empty() {
            "none".to_string()
        } else {
            self.sports
                .iter()
                .map(|s| format!("{} ({})", s.name, s.frequency))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let p = &self.personality;
        format!(
            "Name: {}\nAge: {}\nLanguage: {}\nInterests: {}\nSport: {}\nJob: {}\nPersonality:\n- Openness: {}\n- Conscientiousness: {}\n- Extraversion: {}\n- Agreeableness: {}\n- Neuroticism: {}\nProbability of yoga success: {:.0}%\n",
            self.name,
            self.age,
            self.language,
            self.interests.join(", "),
            sports,
            self.job,
            p.openness.as_str(),
            p.conscientiousness.as_str(),
            p.extraversion.as_str(),
            p.agreeableness.as_str(),
            p.neuroticism.as_str(),
            self.yoga_success * 100.0
        )
    }
}

/// Every `*.toml` bio in `dir`, sorted by file name; names (and first names,
/// which the tutor hears) must be unique.
pub fn load_dir(dir: &Path) -> Result<Vec<Bio>, BioError> {
    let read_err = |source| BioError::Read {
        path: dir.into(),
        source,
    };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(read_err)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut bios = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).map_err(|source| BioError::Read {
            path: f.clone(),
            source,
        })?;
        bios.push(Bio::parse(f, &text)?);
    }
    if let Some(m) = duplicates(&bios) {
        return Err(BioError::Invalid {
            path: dir.into(),
            message: m,
        });
    }
    if bios.is_empty() {
        return Err(BioError::Invalid {
            path: dir.into(),
            message: "no .toml bios in this folder".into(),
        });
    }
    Ok(bios)
}

/// A message naming a repeated full or first name, if any.
pub fn duplicates(bios: &[Bio]) -> Option<String> {
    let mut full = BTreeSet::new();
    let mut first = BTreeSet::new();
    for b in bios {
        if !full.insert(b.name.to_lowercase()) {
            return Some(format!("two bios are called {:?}", b.name));
        }
        if !first.insert(b.first_name().to_lowercase()) {
            return Some(format!(
                "two bios share the first name {:?} (the tutor knows people by first name)",
                b.first_name()
            ));
        }
    }
    None
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn sample() -> Bio {
        Bio {
            name: "Alex Novak".into(),
            age: 32,
            language: Lang::En,
            interests: vec!["photography".into(), "science fiction".into()],
            sports: vec![Sport {
                name: "cycling".into(),
                frequency: "on weekends".into(),
            }],
            job: "teacher".into(),
            personality: Personality {
                openness: Trait::High,
                conscientiousness: Trait::Moderate,
                extraversion: Trait::Moderate,
                agreeableness: Trait::Moderate,
                neuroticism: Trait::Moderate,
            },
            yoga_success: 0.85,
        }
    }

    #[test]
    fn round_trips_and_validates() {
        let b = sample();
        let back = Bio::parse(Path::new("a.toml"), &b.to_toml()).unwrap();
        assert_eq!(back, b);
        assert_eq!(b.file_name(), "alex_novak.toml");
        let mut bad = b.clone();
        bad.age = 7;
        bad.yoga_success = 1.5;
        bad.name = "Alex".into();
        let errs = bad.check().unwrap_err();
        assert_eq!(errs.len(), 3, "{errs:?}");
        let e = Bio::parse(Path::new("x.toml"), "name = \"A B\"")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("x.toml: ") && e.contains("missing field"),
            "{e}"
        );
    }

    #[test]
    fn duplicate_first_names_are_refused() {
        let a = sample();
        let mut b = sample();
        b.name = "Alex Rossi".into();
        assert!(duplicates(&[a.clone(), b]).unwrap().contains("first name"));
        let mut c = sample();
        c.name = "Bea Rossi".into();
        assert!(duplicates(&[a, c]).is_none());
    }
}

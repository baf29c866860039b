//! Entity resolution: the key a concept is stored under, so that "Swimming",
//! "swimming " and "swims"-free plural forms ("hobbies", "poses") meet in one
//! node, and a pose's Italian name or Sanskrit alias meets its English one.

use crate::trainer::PoseLibrary;
use std::collections::HashMap;

/// Maps pose names, display names and aliases (any language) to the canonical
/// pose name.
#[derive(Debug, Clone, Default)]
pub struct Resolver {
    poses: HashMap<String, (String, u8)>,
}

impl Resolver {
    pub fn new(poses: &PoseLibrary) -> Self {
        let mut map = HashMap::new();
        for p in poses.all() {
            let mut names = vec![
                p.name.clone(),
                p.name.replace('_', " "),
                p.display.en.clone(),
                p.display.it.clone(),
            ];
            names.extend(p.aliases.iter().cloned());
            for n in names {
                map.insert(normalise(&n), (p.name.clone(), p.level));
                map.insert(strip_pose_words(&normalise(&n)), (p.name.clone(), p.level));
            }
        }
        map.remove("");
        Resolver { poses: map }
    }

    /// The canonical pose name and level for any of its names.
    pub fn pose(&self, name: &str) -> Option<(&str, u8)> {
        let n = normalise(name);
        self.poses
            .get(&n)
            .or_else(|| self.poses.get(&strip_pose_words(&n)))
            .or_else(|| self.poses.get(&singular(&n)))
            .map(|(p, l)| (p.as_str(), *l))
    }

    /// The key of a node of `label` called `name`.
    pub fn key(&self, label: &str, name: &str) -> String {
        match label {
            "YogaPose" => self
                .pose(name)
                .map(|(p, _)| p.to_string())
                .unwrap_or_else(|| singular(&normalise(name))),
            // Names of people, free text and languages are not singularised.
            "Person" | "Feedback" | "Session" | "Language" | "TrainingLevel" => normalise(name),
            _ => singular(&strip_article(&normalise(name))),
        }
    }
}

/// Lowercase, trimmed, inner whitespace collapsed, outer punctuation dropped.
pub fn normalise(s: &str) -> String {
    let lowered = s.to_lowercase();
    let words: Vec<&str> = lowered.split_whitespace().collect();
    words
        .join(" ")
        .trim_matches(|c: char| !c.is_alphanumeric())
        .to_string()
}

fn strip_article(s: &str) -> String {
    for a in [
        "a ", "an ", "the ", "il ", "lo ", "la ", "un ", "una ", "some ",
    ] {
        if let Some(rest) = s.strip_prefix(a) {
            return rest.to_string();
        }
    }
    s.to_string()
}

fn strip_pose_words(s: &str) -> String {
    let mut out = s.to_string();
    for w in [
        " pose",
        "posizione dell'",
        "posizione della ",
        "posizione del ",
        "posizione ",
    ] {
        out = out.replace(w, "");
    }
    out.trim().to_string()
}

/// English plural to singular on the last word: hobbies → hobby, poses → pose,
/// classes → class; words that only look plural (tennis, yoga class) stay.
pub fn singular(s: &str) -> String {
    let (head, last) = match s.rfind(' ') {
        Some(i) => (&s[..=i], &s[i + 1..]),
        None => ("", s),
    };
    const KEEP: [&str; 12] = [
        "tennis",
        "pilates",
        "gymnastics",
        "athletics",
        "aerobics",
        "news",
        "chess",
        "series",
        "physics",
        "crossfit",
        "bus",
        "yes",
    ];
    let one = if last.len() <= 3
        || KEEP.contains(&last)
        || last.ends_with("ss")
        || last.ends_with("us")
        || last.ends_with("is")
    {
        last.to_string()
    } else if let Some(stem) = last.strip_suffix("ies") {
        format!("{stem}y")
    } else if last.ends_with("sses")
        || last.ends_with("shes")
        || last.ends_with("ches")
        || last.ends_with("xes")
    {
        last[..last.len() - 2].to_string()
    } else if let Some(stem) = last.strip_suffix('s') {
        stem.to_string()
    } else {
        last.to_string()
    };
    format!("{head}{one}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn case_space_and_plurals_meet() {
        let r = Resolver::default();
        assert_eq!(r.key("Sport", " Swimming "), "swimming");
        assert_eq!(r.key("Hobby", "Hobbies"), "hobby");
        assert_eq!(r.key("Hobby", "board games"), "board game");
        assert_eq!(r.key("Sport", "Tennis"), "tennis");
        assert_eq!(r.key("Sport", "boxes"), "box");
        assert_eq!(r.key("Interest", "the Classes"), "class");
        assert_eq!(r.key("Person", "Giulia  Rossi"), "giulia rossi");
    }

    #[test]
    fn pose_aliases_meet_the_english_name() {
        let r = Resolver::new(&PoseLibrary::embedded());
        assert_eq!(r.key("YogaPose", "Tree pose"), "tree");
        assert_eq!(r.key("YogaPose", "albero"), "tree");
        assert_eq!(r.key("YogaPose", "posizione dell'albero"), "tree");
        assert_eq!(r.key("YogaPose", "vrksasana"), "tree");
        assert_eq!(r.key("YogaPose", "trees"), "tree");
        assert_eq!(r.pose("half moon").map(|p| p.0), Some("half_moon"));
    }
}

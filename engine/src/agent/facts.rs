//! Facts about the user, captured by code from their own words as they say
//! them. The summary's fields come from here, not from the model: the 0.5B
//! model, asked after the session, copied facts from its prompt's worked
//! example into users who never said them and mixed fields. Here a fact is a
//! clause the user said, filed under the field its words point to, so nothing
//! in `Summary.txt` is invented; what the cue lists miss is lost, and the
//! dialogue evaluation counts it.

use crate::agent::intent::normalise;
use serde::{Deserialize, Serialize};

/// The profiling questions, asked in this order while unknown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Slot {
    Sports,
    Yoga,
}

#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Facts {
    pub current_sports: Vec<String>,
    pub hobbies: Vec<String>,
    pub past_sports: Vec<String>,
    pub yoga_experience: Vec<String>,
    pub difficulties: Vec<String>,
    pub feedback: Vec<String>,
}

impl Facts {
    pub fn is_empty(&self) -> bool {
        *self == Facts::default()
    }

    /// The summary's fields, keys as in [`crate::memory::dataset::summary::FIELDS`].
    pub fn field(&self, key: &str) -> &[String] {
        match key {
            "current_sports" => &self.current_sports,
            "hobbies" => &self.hobbies,
            "past_sports" => &self.past_sports,
            "yoga_experience" => &self.yoga_experience,
            "difficulties" => &self.difficulties,
            "feedback" => &self.feedback,
            _ => &[],
        }
    }

    fn add(list: &mut Vec<String>, item: String) {
        let n = normalise(&item);
        if !item.is_empty() && !list.iter().any(|x| normalise(x) == n) {
            list.push(item);
        }
    }
}

const SPORTS: &[&str] = &[
    "football",
    "soccer",
    "calcio",
    "calcetto",
    "futsal",
    "basketball",
    "basket",
    "volleyball",
    "pallavolo",
    "beach volley",
    "tennis",
    "padel",
    "squash",
    "badminton",
    "ping pong",
    "table tennis",
    "golf",
    "rugby",
    "baseball",
    "cricket",
    "hockey",
    "handball",
    "pallamano",
    "run",
    "runs",
    "running",
    "jogging",
    "jog",
    "corsa",
    "corro",
    "correre",
    "marathon",
    "maratona",
    "swim",
    "swims",
    "swimming",
    "nuoto",
    "nuotare",
    "nuoto",
    "piscina",
    "pool",
    "cycling",
    "cycle",
    "bike",
    "biking",
    "bici",
    "bicicletta",
    "ciclismo",
    "mountain bike",
    "spinning",
    "gym",
    "palestra",
    "weights",
    "weightlifting",
    "pesi",
    "crossfit",
    "pilates",
    "hiking",
    "hike",
    "trekking",
    "escursioni",
    "climbing",
    "arrampicata",
    "bouldering",
    "boxing",
    "boxe",
    "pugilato",
    "karate",
    "judo",
    "taekwondo",
    "kickboxing",
    "martial arts",
    "arti marziali",
    "fencing",
    "scherma",
    "rowing",
    "canottaggio",
    "canoe",
    "kayak",
    "surf",
    "surfing",
    "sailing",
    "vela",
    "ski",
    "skiing",
    "sci",
    "sciare",
    "snowboard",
    "skating",
    "pattinaggio",
    "dance",
    "dancing",
    "danza",
    "ballo",
    "ballare",
    "zumba",
    "athletics",
    "atletica",
    "triathlon",
    "walk",
    "walks",
    "walking",
    "camminata",
    "camminate",
    "nordic walking",
    "horse riding",
    "riding",
    "equitazione",
    "archery",
    "tiro con l'arco",
    "gymnastics",
    "ginnastica",
    "aerobics",
    "aerobica",
    "water polo",
    "pallanuoto",
    "sport",
    "sports",
    "skateboard*",
    "skate",
    "aquafit",
    "acquagym",
    "aqua*",
    "parkour",
    "frisbee",
    "bowling",
    "darts",
    "snooker",
    "pool",
    "lifting",
    "workout",
    "workouts",
    "allenamento",
    "allenarmi",
    "mi alleno",
    "spinning",
    "cardio",
    "fitness",
];

const HOBBIES: &[&str] = &[
    "reading",
    "read",
    "books",
    "leggere",
    "lettura",
    "libri",
    "painting",
    "paint",
    "dipingere",
    "pittura",
    "drawing",
    "disegnare",
    "disegno",
    "cooking",
    "cook",
    "baking",
    "cucinare",
    "cucina",
    "music",
    "musica",
    "guitar",
    "chitarra",
    "piano",
    "pianoforte",
    "violin",
    "violino",
    "sing",
    "singing",
    "cantare",
    "canto",
    "gardening",
    "garden",
    "giardinaggio",
    "giardino",
    "orto",
    "knitting",
    "maglia",
    "sewing",
    "cucito",
    "photography",
    "photos",
    "fotografia",
    "foto",
    "video games",
    "videogames",
    "videogiochi",
    "gaming",
    "games",
    "chess",
    "scacchi",
    "board games",
    "giochi da tavolo",
    "movies",
    "films",
    "cinema",
    "film",
    "series",
    "serie",
    "travel",
    "travelling",
    "traveling",
    "viaggiare",
    "viaggi",
    "pottery",
    "ceramica",
    "crafts",
    "writing",
    "write",
    "scrivere",
    "scrittura",
    "poetry",
    "poesia",
    "theatre",
    "theater",
    "teatro",
    "birdwatching",
    "fishing",
    "pesca",
    "puzzles",
    "crosswords",
    "cruciverba",
    "volunteering",
    "volontariato",
    "dog",
    "cane",
    "cat",
    "gatto",
    "podcasts",
    "podcast",
    "coding",
    "programming",
    "programmare",
    "meditation",
    "meditazione",
    "hobby",
    "hobbies",
    "mi piace",
    "mi piacciono",
    "adoro",
    "amo",
    "i like",
    "i love",
    "i enjoy",
    "passione",
    "passion",
    "collezion*",
    "collect*",
    "knit",
    "drums",
    "batteria",
    "i'm into",
    "into",
    "lego",
    "anime",
    "manga",
    "bake",
    "crochet",
    "uncinetto",
    "dj",
    "comics",
    "fumetti",
];

const PAST: &[&str] = &[
    "used to",
    "when i was",
    "as a kid",
    "as a child",
    "at school",
    "in school",
    "in college",
    "at university",
    "years ago",
    "in the past",
    "no longer",
    "not anymore",
    "anymore",
    "any more",
    "i stopped",
    "stopped",
    "gave up",
    "i quit",
    "quit",
    "former",
    "ex",
    "da giovane",
    "da piccolo",
    "da piccola",
    "da ragazzo",
    "da ragazza",
    "da bambino",
    "da bambina",
    "a scuola",
    "all'universita",
    "anni fa",
    "una volta",
    "in passato",
    "non piu",
    "ho smesso",
    "smesso",
    "facevo",
    "giocavo",
    "praticavo",
    "correvo",
    "nuotavo",
    "played",
    "did",
    "was",
    "ho fatto",
    "ho giocato",
    "ho praticato",
];

const NONE: &[&str] = &[
    "no",
    "none",
    "nothing",
    "not really",
    "no sport",
    "no sports",
    "don't do",
    "dont do",
    "do not do",
    "don't play",
    "i don't",
    "never",
    "nessuno",
    "nessuna",
    "niente",
    "nulla",
    "non faccio",
    "non pratico",
    "non gioco",
    "mai",
    "no sport",
    "nessuno sport",
];

const DIFFICULT: &[&str] = &[
    "hard",
    "harder",
    "hardest",
    "difficult",
    "tough",
    "tricky",
    "struggle",
    "struggled",
    "struggling",
    "hurt",
    "hurts",
    "hurting",
    "pain",
    "painful",
    "ache",
    "aches",
    "sore",
    "stiff",
    "wobbly",
    "wobble",
    "balance",
    "fall",
    "fell",
    "falling",
    "tired",
    "exhausting",
    "cramp",
    "dizzy",
    "couldn't",
    "could not",
    "can't",
    "cannot",
    "difficile",
    "difficili",
    "dura",
    "duro",
    "faticoso",
    "faticosa",
    "fatica",
    "male",
    "dolore",
    "fa male",
    "mi fa male",
    "equilibrio",
    "cado",
    "caduta",
    "stanco",
    "stanca",
    "rigido",
    "rigida",
    "crampo",
    "non riesco",
    "non ci riesco",
    "non sono riuscito",
    "non sono riuscita",
    "scricchiolato",
    "cracked",
    "tremano",
    "shaking",
    "shaky",
];

/// Cut an utterance into clauses: sentences, then "and"/"but"/"e"/"ma".
pub fn clauses(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for sentence in text.split(['.', '!', '?', ';', '\n']) {
        let mut parts = vec![sentence.to_string()];
        for sep in [
            ",", " and ", " but ", " e ", " ma ", " però ", " pero ", " also ", " anche ",
        ] {
            parts = parts
                .iter()
                .flat_map(|p| p.split(sep).map(str::to_string).collect::<Vec<_>>())
                .collect();
        }
        for p in parts {
            let p = tidy_clause(&p);
            if !p.is_empty() {
                out.push(p);
            }
        }
    }
    out
}

/// A clause as a fact: trimmed, leading fillers and pronouns dropped
/// ("Well, I play football twice a week" → "play football twice a week").
fn tidy_clause(p: &str) -> String {
    let mut s = p
        .trim()
        .trim_matches(|c: char| c == '"' || c == '\'')
        .trim();
    loop {
        let lower = s.to_lowercase();
        let mut cut = None;
        for lead in [
            "well ", "oh ", "so ", "yes ", "yeah ", "no ", "um ", "hmm ", "ok ", "okay ", "and ",
            "but ", "also ", "then ", "beh ", "allora ", "si ", "sì ", "ehm ", "mah ", "e ", "ma ",
            "poi ", "anche ",
        ] {
            if lower.starts_with(lead) {
                cut = Some(lead.len());
                break;
            }
        }
        match cut {
            Some(n) => s = s[n..].trim_start(),
            None => break,
        }
    }
    s.trim().to_string()
}

fn words_count(s: &str) -> usize {
    s.split_whitespace().count()
}

fn has(norm: &str, cues: &[&str]) -> bool {
    cues.iter().any(|c| {
        let c = normalise(c);
        let c = c.trim();
        if let Some(stem) = c.strip_suffix('*') {
            norm.contains(&format!(" {stem}"))
        } else {
            norm.contains(&format!(" {c} "))
        }
    })
}

/// Whether an answer to the sports question answers it ("no" does; "bananas
/// are my favourite colour" does not).
pub fn answers_sports(text: &str) -> bool {
    let n = normalise(text);
    has(&n, SPORTS)
        || has(&n, HOBBIES)
        || has(&n, NONE)
        || has(
            &n,
            &[
                "play",
                "practice",
                "practise",
                "train",
                "go to",
                "every",
                "times a week",
                "once a week",
                "weekend",
                "weekends",
                "faccio",
                "pratico",
                "gioco",
                "vado",
                "ogni",
                "volte a settimana",
                "volta a settimana",
                "weekend",
                "domenica",
                "sunday",
                "sundays",
                "monday",
                "mondays",
                "i do",
                "do",
                "into",
                "like",
                "love",
                "enjoy",
                "mostly",
                "sometimes",
                "a volte",
                "spesso",
                "often",
                "tuesdays",
                "wednesdays",
                "thursdays",
                "fridays",
                "saturdays",
                "lunedi",
                "martedi",
                "mercoledi",
                "giovedi",
                "venerdi",
                "sabato",
                "mi piace",
                "amo",
                "adoro",
                "nothing",
                "lavoro",
                "work",
            ],
        )
}

/// Whether the words talk about yoga (a volunteered yoga experience).
pub fn mentions_yoga(text: &str) -> bool {
    normalise(text).contains(" yoga ")
}

/// File the clauses of an utterance under the fields their words point to.
/// `asked`: the slot the tutor asked about just before, if any, so that a
/// bare answer ("no", "twice, on Sundays") is filed under it.
pub fn capture(facts: &mut Facts, text: &str, asked: Option<Slot>) -> Vec<Slot> {
    let mut filled = Vec::new();
    let all = normalise(text);
    let mut sport_seen = false;
    for clause in clauses(text) {
        let n = normalise(&clause);
        let yoga = n.contains(" yoga ");
        let sport = has(&n, SPORTS);
        let hobby = has(&n, HOBBIES);
        let past = has(&n, PAST);
        if yoga && !sport {
            // "yoga" with the robot is the session, not their experience.
            if !has(&n, &["with a robot", "con un robot", "try yoga", "provare"]) {
                Facts::add(&mut facts.yoga_experience, never_or(&clause));
                filled.push(Slot::Yoga);
            }
            continue;
        }
        let strong_past = has(
            &n,
            &[
                "used to",
                "at school",
                "in school",
                "as a kid",
                "da giovane",
                "da ragazzo",
                "da ragazza",
                "a scuola",
                "facevo",
                "giocavo",
                "praticavo",
            ],
        );
        if (sport || (strong_past && asked == Some(Slot::Sports))) && past {
            Facts::add(&mut facts.past_sports, clause.clone());
            sport_seen = true;
        } else if sport && !has(&n, NONE) {
            Facts::add(&mut facts.current_sports, clause.clone());
            sport_seen = true;
        } else if hobby {
            Facts::add(&mut facts.hobbies, clause.clone());
            sport_seen = true;
        } else if asked == Some(Slot::Sports)
            && !has(&n, NONE)
            && has(
                &n,
                &[
                    "i do", "do", "play", "practice", "practise", "go", "faccio", "pratico",
                    "gioco", "vado", "corro",
                ],
            )
        {
            // "I do aquafit on Mondays": an activity the word lists lack.
            Facts::add(&mut facts.current_sports, clause.clone());
            sport_seen = true;
        }
    }
    match asked {
        Some(Slot::Sports) if answers_sports(text) => {
            if !sport_seen && has(&all, NONE) {
                Facts::add(&mut facts.current_sports, "none".into());
            } else if !sport_seen {
                // "twice a week, on Sundays": an answer without a sport word.
                let c = tidy_clause(text);
                if words_count(&c) > 0 {
                    Facts::add(&mut facts.current_sports, c);
                }
            }
            filled.push(Slot::Sports);
        }
        Some(Slot::Yoga)
            if !filled.contains(&Slot::Yoga) && !crate::agent::intent::is_filler(text) =>
        {
            let c = tidy_clause(text);
            let never = has(
                &all,
                &["no", "never", "mai", "nope", "not really", "nessuna"],
            ) && words_count(&c) <= 4;
            Facts::add(
                &mut facts.yoga_experience,
                if never { "never".into() } else { c },
            );
            filled.push(Slot::Yoga);
        }
        _ => {}
    }
    if sport_seen {
        filled.push(Slot::Sports);
    }
    filled
}

/// A yoga answer that says "never" is filed as that word ("mai" in Italian),
/// anything with some experience in it as the user said it.
fn never_or(clause: &str) -> String {
    let n = normalise(clause);
    let negative = has(
        &n,
        &[
            "no",
            "never",
            "mai",
            "nope",
            "not really",
            "nessuna",
            "non ho",
            "haven't",
            "have not",
            "didn't",
            "not",
        ],
    );
    let some = has(
        &n,
        &[
            "once",
            "few",
            "some",
            "classes",
            "class",
            "lezioni",
            "lezione",
            "years",
            "anni",
            "a little",
            "un po",
            "qualche",
            "ho fatto",
            "una volta",
            "sometimes",
            "a volte",
            "bit",
            "stretch",
            "video",
            "app",
            "online",
            "used to",
            "facevo",
        ],
    );
    if negative && !some {
        if n.contains(" mai ") || n.contains(" nessuna ") || n.contains(" non ") {
            "mai".into()
        } else {
            "never".into()
        }
    } else {
        clause.to_string()
    }
}

/// What was hard, from a comment during the training or the feedback.
pub fn capture_difficulties(facts: &mut Facts, text: &str) {
    for clause in clauses(text) {
        let n = normalise(&clause);
        if has(&n, DIFFICULT)
            && !has(
                &n,
                &["not hard", "not difficult", "non difficile", "not too hard"],
            )
        {
            Facts::add(&mut facts.difficulties, clause);
        }
    }
}

/// The user's feedback on the session, as they said it, clause by clause:
/// what was hard goes under difficulties, the rest under feedback.
pub fn capture_feedback(facts: &mut Facts, text: &str) {
    for clause in clauses(text) {
        let n = normalise(&clause);
        if has(&n, DIFFICULT)
            && !has(
                &n,
                &["not hard", "not difficult", "non difficile", "not too hard"],
            )
        {
            Facts::add(&mut facts.difficulties, clause);
        } else if !crate::agent::intent::is_filler(&clause) && words_count(&clause) > 0 {
            Facts::add(&mut facts.feedback, clause);
        }
    }
}

/// The level a new user's yoga experience points to: 1 for none or a little,
/// 2 for regular practice, 3 for teachers and advanced practitioners.
pub fn level_for(facts: &Facts) -> u8 {
    let all = normalise(&facts.yoga_experience.join(". "));
    if has(
        &all,
        &[
            "teacher",
            "instructor",
            "advanced",
            "expert",
            "insegnante",
            "istruttore",
            "istruttrice",
            "avanzato",
            "avanzata",
            "esperto",
            "esperta",
        ],
    ) {
        3
    } else if has(
        &all,
        &[
            "every week",
            "every day",
            "regularly",
            "often",
            "for years",
            "years",
            "twice a week",
            "ogni settimana",
            "ogni giorno",
            "regolarmente",
            "spesso",
            "da anni",
            "anni",
            "volte a settimana",
        ],
    ) && !has(
        &all,
        &["years ago", "anni fa", "once", "una volta", "never", "mai"],
    ) {
        2
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sports_hobbies_and_the_past() {
        let mut f = Facts::default();
        let filled = capture(
            &mut f,
            "I play football twice a week and I go cycling on Sundays.",
            Some(Slot::Sports),
        );
        assert!(filled.contains(&Slot::Sports));
        assert_eq!(f.current_sports.len(), 2, "{f:?}");
        let mut g = Facts::default();
        capture(
            &mut g,
            "I used to play volleyball at school, now I love painting.",
            None,
        );
        assert_eq!(g.past_sports.len(), 1, "{g:?}");
        assert_eq!(g.hobbies.len(), 1, "{g:?}");
    }

    #[test]
    fn a_non_answer_fills_nothing() {
        let mut f = Facts::default();
        let filled = capture(
            &mut f,
            "Bananas are my favourite colour.",
            Some(Slot::Sports),
        );
        assert!(filled.is_empty());
        let filled = capture(&mut f, "No, nessuno sport.", Some(Slot::Sports));
        assert_eq!(filled, vec![Slot::Sports]);
        assert_eq!(f.current_sports, vec!["none".to_string()]);
    }

    #[test]
    fn yoga_answers() {
        let mut f = Facts::default();
        capture(
            &mut f,
            "No, I have never done yoga before.",
            Some(Slot::Yoga),
        );
        assert_eq!(f.yoga_experience.len(), 1);
        assert_eq!(level_for(&f), 1);
        let mut g = Facts::default();
        capture(
            &mut g,
            "Sì, lo pratico da anni ogni settimana",
            Some(Slot::Yoga),
        );
        assert_eq!(level_for(&g), 2);
    }
}

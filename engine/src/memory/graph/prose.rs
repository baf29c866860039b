//! Facts read by code from a paper summary's third-person prose ("The user
//! plays tennis twice a week and goes swimming on Sundays."): the fields are
//! labelled, the sentences are short and formulaic, and a word list does in
//! microseconds what the small model did in half a minute and got wrong
//! (pose names as sports, "not extensively" as a sport, a person related to
//! herself). The narrative layout's paragraphs are cut into clauses and each
//! clause filed under a field by its words first.

use super::ingest::Fact;
use super::lexicon::{self, find_all, has_words, BODY, HOBBIES, HOBBY_WEAK_FORMS, SPORTS};
use super::model::Props;
use super::resolve::Resolver;
use crate::memory::dataset::paper::{says_nothing, sentences, PaperSummary};
use serde_json::json;

/// Someone else's activity ("her husband plays golf") is not the user's:
/// these words after a possessive ("her", "his", "il") make the subject
/// another person; after "with" they are company ("with a colleague").
const OTHERS: &[&str] = &[
    "husband",
    "wife",
    "partner",
    "son",
    "daughter",
    "children",
    "kids",
    "brother",
    "sister",
    "mother",
    "father",
    "mum",
    "mom",
    "dad",
    "friend",
    "friends",
    "colleague",
    "boyfriend",
    "girlfriend",
    "grandson",
    "granddaughter",
    "grandchildren",
    "roommate",
    "flatmate",
    "marito",
    "moglie",
    "figlio",
    "figlia",
    "figli",
    "fratello",
    "sorella",
    "madre",
    "padre",
    "mamma",
    "papà",
    "amico",
    "amica",
    "amici",
    "collega",
    "fidanzato",
    "fidanzata",
    "nipote",
    "coinquilino",
    "coinquilina",
    "compagno",
    "compagna",
];

const POSSESSIVES: &[&str] = &[
    "her", "his", "their", "user's", "il", "la", "suo", "sua", "suoi", "sue", "i", "le",
];

/// A wish is no fact ("would like to try climbing").
const WISHES: &[&str] = &[
    "would like to",
    "would love to",
    "wants to",
    "want to",
    "wishes to",
    "hopes to",
    "plans to",
    "planning to",
    "thinking of",
    "thinking about",
    "considering",
    "interested in trying",
    "would like to start",
    "vorrebbe",
    "piacerebbe",
    "desidera",
    "spera di",
    "pensa di",
    "intende",
    "keeps asking",
];

/// A sport talked about, watched or passed by is not one the user does.
const NOT_DOING: &[&str] = &[
    "talking about",
    "talked about",
    "watches",
    "watching",
    "watched",
    "on tv",
    "fan of",
    "guarda",
    "in tv",
    "tifoso",
];

/// Words that put an activity in the past ("used to play volleyball").
const PAST: &[&str] = &[
    "past sport",
    "past sports",
    "at college",
    "used to",
    "no longer",
    "not anymore",
    "any more",
    "anymore",
    "stopped",
    "gave up",
    "quit",
    "had to stop",
    "has stopped",
    "in the past",
    "years ago",
    "previously",
    "formerly",
    "as a child",
    "as a kid",
    "as a teenager",
    "when he was",
    "when she was",
    "when they were",
    "when younger",
    "in high school",
    "at school",
    "in college",
    "at university",
    "in his youth",
    "in her youth",
    "in his twenties",
    "in her twenties",
    "until",
    "competed",
    "in passato",
    "da giovane",
    "da ragazzo",
    "da ragazza",
    "da bambino",
    "da bambina",
    "smesso",
    "non più",
    "praticava",
    "giocava",
    "faceva",
    "nuotava",
    "correva",
    "ha praticato",
    "ha giocato",
    "anni fa",
    "fino al",
    "fino a",
    "all'università",
];

/// Simple-past verbs: past unless "has"/"have" stands before them ("has
/// played tennis for years" is current).
const PAST_VERBS: &[&str] = &[
    "played",
    "swam",
    "did",
    "practiced",
    "practised",
    "ran",
    "rowed",
    "skied",
    "climbed",
    "cycled",
    "danced",
    "boxed",
    "fenced",
];

/// Negation of the clause's activity.
const NEGATIONS: &[&str] = &[
    "does not",
    "doesn't",
    "do not",
    "don't",
    "did not",
    "didn't",
    "not",
    "never",
    "no sport",
    "any sport",
    "non",
    "nessuno sport",
    "mai",
];

/// Frequency phrases, matched at word edges: heads and how far they reach.
const FREQUENCY_HEADS: &[&str] = &[
    "once",
    "twice",
    "three times",
    "four times",
    "five times",
    "two times",
    "several times",
    "a few times",
    "2 times",
    "3 times",
    "4 times",
    "5 times",
    "every",
    "each",
    "on weekends",
    "at weekends",
    "at the weekend",
    "on the weekend",
    "on sundays",
    "on saturdays",
    "on mondays",
    "on tuesdays",
    "on wednesdays",
    "on thursdays",
    "on fridays",
    "on sunday",
    "on saturday",
    "on monday",
    "on tuesday",
    "on wednesday",
    "on thursday",
    "on friday",
    "nel weekend",
    "il weekend",
    "al weekend",
    "daily",
    "weekly",
    "monthly",
    "regularly",
    "occasionally",
    "sometimes",
    "often",
    "rarely",
    "from time to time",
    "in winter",
    "in summer",
    "in the winter",
    "in the summer",
    "ogni",
    "una volta",
    "due volte",
    "tre volte",
    "quattro volte",
    "cinque volte",
    "tutti i giorni",
    "tutte le settimane",
    "nel fine settimana",
    "il fine settimana",
    "nei weekend",
    "il sabato",
    "la domenica",
    "il lunedì",
    "il martedì",
    "il mercoledì",
    "il giovedì",
    "il venerdì",
    "regolarmente",
    "occasionalmente",
    "ogni tanto",
    "a volte",
    "spesso",
    "raramente",
    "quotidianamente",
    "d'estate",
    "d'inverno",
    "in estate",
    "in inverno",
];

/// Words a frequency phrase runs through after its head.
const FREQUENCY_TAIL: &[&str] = &[
    "a",
    "per",
    "the",
    "week",
    "weeks",
    "fortnight",
    "month",
    "months",
    "day",
    "days",
    "morning",
    "mornings",
    "evening",
    "evenings",
    "afternoon",
    "afternoons",
    "night",
    "nights",
    "weekend",
    "weekends",
    "sunday",
    "saturday",
    "monday",
    "tuesday",
    "wednesday",
    "thursday",
    "friday",
    "other",
    "few",
    "year",
    "summer",
    "winter",
    "alla",
    "al",
    "settimana",
    "settimane",
    "mese",
    "giorno",
    "giorni",
    "mattina",
    "sera",
    "domenica",
    "sabato",
    "lunedì",
    "martedì",
    "mercoledì",
    "giovedì",
    "venerdì",
    "anno",
    "estate",
    "inverno",
    "altro",
];

/// The frequency phrases in `text` (lowercase), where each starts.
fn frequencies(text: &str) -> Vec<(usize, String)> {
    let mut out: Vec<(usize, String)> = Vec::new();
    for head in FREQUENCY_HEADS {
        let mut from = 0;
        while let Some(i) = has_words(&text[from..], head) {
            let at = from + i;
            from = at + head.len();
            let mut phrase: Vec<&str> = head.split_whitespace().collect();
            for w in text[at + head.len()..].split_whitespace() {
                let w = w.trim_matches(|c: char| !c.is_alphanumeric());
                if w.is_empty() || !FREQUENCY_TAIL.contains(&w) || phrase.len() >= 5 {
                    break;
                }
                phrase.push(w);
            }
            while phrase
                .last()
                .is_some_and(|w| matches!(*w, "a" | "per" | "the" | "alla" | "al"))
            {
                phrase.pop();
            }
            // "every" or "once" with nothing after says too little ("once tried").
            let bare = phrase.len() == head.split_whitespace().count();
            if bare && matches!(*head, "every" | "each" | "ogni" | "once" | "una volta") {
                continue;
            }
            // A longer phrase at the same place wins ("once a week" over "a").
            match out.iter_mut().find(|(a, _)| *a == at) {
                Some(o) if o.1.len() < phrase.join(" ").len() => o.1 = phrase.join(" "),
                Some(_) => {}
                None => out.push((at, phrase.join(" "))),
            }
        }
    }
    out.sort();
    // A phrase inside another one ("a week" in "once a week") is that one.
    let spans: Vec<(usize, usize)> = out.iter().map(|(a, p)| (*a, a + p.len())).collect();
    out.into_iter()
        .filter(|(a, p)| !spans.iter().any(|&(s, e)| s < *a && *a + p.len() <= e))
        .collect()
}

/// Lowercase with quotes and brackets turned to spaces, so a quoted pose
/// name is a word like any other.
fn flat(s: &str) -> String {
    s.to_lowercase()
        .chars()
        .map(|c| {
            if "\"“”«»()[]`’".contains(c) {
                if c == '’' {
                    '\''
                } else {
                    ' '
                }
            } else {
                c
            }
        })
        .collect()
}

fn split_all(parts: Vec<String>, seps: &[&str]) -> Vec<String> {
    let mut parts = parts;
    for sep in seps {
        parts = parts
            .iter()
            .flat_map(|p| p.split(sep).map(str::to_string).collect::<Vec<_>>())
            .collect();
    }
    parts
        .into_iter()
        .map(|p| p.trim().trim_matches(',').trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

/// Clauses of a sentence: split at ", but", ";", ":", " while ", " whereas ".
fn clauses(sentence: &str) -> Vec<String> {
    split_all(
        vec![sentence.to_string()],
        &[
            ": ",
            "; ",
            " but ",
            " while ",
            " whereas ",
            " however ",
            ", although ",
            " although ",
            ", though ",
            " ma ",
            " mentre ",
            " però ",
            " anche se ",
            // "joined his girlfriend at the climbing wall and now climbs
            // twice a week": someone else, then the user's own sport.
            " and now ",
            " e ora ",
        ],
    )
}

/// Units of a training sentence that can each be a difficulty or a piece of
/// feedback: "she struggled with her balance in the tree pose and felt her
/// right shoulder in the wrestler pose" is two.
fn units(sentence: &str) -> Vec<String> {
    split_all(
        clauses(sentence),
        &[
            ", and ",
            " and said ",
            " and found ",
            " and felt ",
            " and asked ",
            " and needed ",
            " and her ",
            " and his ",
            // "…in his lower back during the ruota and could not keep his
            // right arm straight in the triangolo": two difficulties.
            " and could not ",
            " and couldn't ",
            " and was unable ",
            " and struggled ",
            " and lost ",
            " and he ",
            " and she ",
            ", so ",
            " e ha ",
            " e non riusciva ",
            " e faticava ",
        ],
    )
}

/// For each activity a clause names, the text after it up to the next one
/// (where its frequency is said), the text before it from the last
/// conjunction ("occasionalmente in palestra", "on weekends he goes
/// surfing"), and the text around it (where a negation or a past marker is).
struct Piece<'c> {
    name: &'static str,
    after: &'c str,
    before: &'c str,
    around: &'c str,
}

fn pieces<'c>(clause: &'c str, hits: &[(usize, usize, &'static str)]) -> Vec<Piece<'c>> {
    hits.iter()
        .enumerate()
        .map(|(i, &(s, _, name))| {
            let next = hits.get(i + 1).map(|h| h.0).unwrap_or(clause.len());
            let prev = if i == 0 { 0 } else { hits[i - 1].1 }.min(s);
            let before = &clause[prev..s];
            let cut = [" and ", " e ", ", "]
                .iter()
                .filter_map(|c| before.rfind(c).map(|j| j + c.len()))
                .max()
                .unwrap_or(0);
            Piece {
                name,
                after: &clause[s..next],
                before: &before[cut..],
                around: &clause[prev..next],
            }
        })
        .collect()
}

fn mentions_pose(resolver: &Resolver, text: &str) -> Option<String> {
    for w in text
        .split(|c: char| !c.is_alphanumeric() && c != '\'')
        .filter(|w| w.len() > 2)
    {
        if let Some((it, _, _)) = lexicon::paper_pose(w) {
            return Some(
                resolver
                    .pose(it)
                    .map(|p| p.0.to_string())
                    .unwrap_or(it.into()),
            );
        }
        if let Some((p, _)) = resolver.pose(w) {
            return Some(p.to_string());
        }
    }
    None
}

fn is_pose_name(resolver: &Resolver, name: &str) -> bool {
    resolver.pose(name).is_some() || lexicon::paper_pose(name).is_some()
}

/// Whether `text` speaks of someone else doing something: a relative or
/// friend after a possessive, not after "with".
fn about_someone_else(text: &str) -> bool {
    let words: Vec<&str> = text
        .split(|c: char| !c.is_alphanumeric() && c != '\'')
        .filter(|w| !w.is_empty())
        .collect();
    words.iter().enumerate().any(|(i, w)| {
        OTHERS.contains(w)
            && i > 0
            && POSSESSIVES.contains(&words[i - 1])
            && !(i > 1 && matches!(words[i - 2], "with" | "con" | "for" | "per" | "like"))
    })
}

fn any_of(text: &str, list: &[&str]) -> bool {
    list.iter().any(|w| has_words(text, w.trim()).is_some())
}

fn is_wish(text: &str) -> bool {
    WISHES.iter().any(|w| text.contains(w))
}

fn is_past(text: &str) -> bool {
    if any_of(text, PAST) {
        return true;
    }
    // "non corre più", "di non correre più da un mese": "non" and "più"
    // with the verb between them.
    let words: Vec<&str> = text.split_whitespace().collect();
    if words.iter().enumerate().any(|(i, w)| {
        *w == "non"
            && words[i + 1..]
                .iter()
                .take(3)
                .any(|w| w.trim_matches(|c: char| !c.is_alphanumeric()) == "più")
    }) {
        return true;
    }
    PAST_VERBS.iter().any(|v| {
        has_words(text, v).is_some_and(|i| {
            let before = text[..i].trim_end();
            !(before.ends_with(" has") || before.ends_with(" have") || before == "has")
        })
    })
}

fn is_negated(text: &str) -> bool {
    any_of(text, NEGATIONS)
}

fn sport_fact(name: &str, current: bool, freq: Option<String>) -> Fact {
    let mut props = Props::new();
    props.insert("current".into(), json!(current));
    if let Some(f) = freq.filter(|_| current) {
        props.insert("frequency".into(), json!(f));
    }
    Fact {
        rel_type: "PRACTISES".into(),
        label: "Sport".into(),
        name: name.into(),
        props,
        custom: false,
    }
}

fn fact(rel: &str, label: &str, name: &str, props: Props) -> Fact {
    Fact {
        rel_type: rel.into(),
        label: label.into(),
        name: name.into(),
        props,
        custom: false,
    }
}

/// Sports in a clause, current or past as the field (or the clause) says.
fn sports(resolver: &Resolver, clause: &str, field_past: bool, out: &mut Vec<Fact>) {
    let c = flat(clause);
    let mut hits: Vec<_> = find_all(SPORTS, &c)
        .into_iter()
        .filter(|h| !is_pose_name(resolver, h.2))
        // "running a Dungeons & Dragons campaign", "runs a bakery": the
        // verb that has an object, not the sport.
        .filter(|h| {
            let form = &c[h.0..h.1];
            let next = c[h.1..].split_whitespace().next().unwrap_or("");
            !(matches!(form, "running" | "runs" | "run" | "ran")
                && matches!(next, "a" | "an" | "the" | "his" | "her" | "their" | "its"))
        })
        // "climbing at an indoor gym": a place, not a sport.
        .filter(|h| {
            let before: Vec<&str> = c[..h.0].split_whitespace().rev().take(3).collect();
            !(before
                .first()
                .is_some_and(|w| matches!(*w, "a" | "an" | "the" | "indoor" | "local"))
                && before.contains(&"at"))
        })
        .collect();
    // "a zumba dance class": two words of one activity, the last one kept.
    let mut i = 0;
    while i + 1 < hits.len() {
        if c[hits[i].1..hits[i + 1].0].trim().is_empty() {
            hits.remove(i);
        } else {
            i += 1;
        }
    }
    // "rows with a pilot gig club": the kind said beside the sport is the sport.
    let names: Vec<&str> = hits.iter().map(|h| h.2).collect();
    hits.retain(|h| !has_kind_among(h.2, &names));
    for p in pieces(&c, &hits) {
        if about_someone_else(p.around) || is_wish(p.around) || any_of(p.around, NOT_DOING) {
            continue;
        }
        let past = field_past || is_past(p.around);
        // "does not play football any more" is a past sport; "does not
        // play football" is none.
        if is_negated(p.around) && !past {
            continue;
        }
        if out.iter().any(|f| f.label == "Sport" && f.name == p.name) {
            continue;
        }
        let freq = frequencies(p.after)
            .into_iter()
            .next()
            .or_else(|| frequencies(p.before).pop())
            .map(|(_, f)| f);
        out.push(sport_fact(p.name, !past, freq));
    }
}

/// Articles, possessives, subjects and verbs an item of a list may carry.
const ITEM_LEADS: &[&str] = &[
    "the user ",
    "l'utente ",
    "he ",
    "she ",
    "they ",
    "also ",
    "still ",
    "recently ",
    "sometimes ",
    "often ",
    "occasionally ",
    "usually ",
    "regularly ",
    "the ",
    "a ",
    "an ",
    "his ",
    "her ",
    "their ",
    "some ",
    "to ",
    "going ",
    "doing ",
    "il ",
    "la ",
    "lo ",
    "l'",
    "i ",
    "gli ",
    "le ",
    "un ",
    "una ",
    "di ",
    "del ",
    "della ",
    "dei ",
    "delle ",
    "ai ",
    "agli ",
    "al ",
    "allo ",
    "alla ",
    "alle ",
];

/// Verbs that open a hobby ("The user enjoys …", "likes", "si dedica a").
const HOBBY_LEADS: &[&str] = &[
    "hobbies include",
    "hobbies are",
    "interests include",
    "interests are",
    "hobby include",
    "hobby is",
    "interest is",
    "is interested in",
    "interested in",
    "is passionate about",
    "passionate about",
    "is fond of",
    "fond of",
    "is keen on",
    "keen on",
    "has a passion for",
    "passion for",
    "keeps busy with",
    "busy with",
    "has recently got into",
    "has got into",
    "got into",
    "has taken up",
    "took up",
    "taken up",
    "has started",
    "started",
    "spends most weekends",
    "spends weekends",
    "spends his free time",
    "spends his time",
    "spends her time",
    "spends their time",
    "spends most evenings",
    "spends most of her free time",
    "spends most of his free time",
    "passa il tempo",
    "spends her free time",
    "spends their free time",
    "spends time",
    "in his free time",
    "in her free time",
    "in their free time",
    "free time",
    "enjoys",
    "enjoy",
    "likes",
    "like",
    "loves",
    "love",
    "plays",
    "goes to",
    "collects",
    "ama",
    "adora",
    "gli piace",
    "le piace",
    "piace",
    "si dedica a",
    "si dedica al",
    "si dedica alla",
    "si dedica ai",
    "giocare ai",
    "giocare a",
    "suonare la",
    "suonare il",
    "appassionato di",
    "appassionata di",
    "passione per",
    "interessato a",
    "interessata a",
    "interessi sono",
    "hobby sono",
    "nel tempo libero",
    "includono",
    "include",
];

/// What ends an item: a circumstance, not part of the hobby.
const ITEM_ENDS: &[&str] = &[
    " for ",
    " with ",
    " in ",
    " at ",
    " on ",
    " online",
    " to relax",
    " whenever",
    " when ",
    " because",
    " since ",
    " as ",
    " every ",
    " con ",
    " per ",
    " nel ",
    " quando ",
];

/// Strip `leads` off the front of `s`, repeatedly.
fn strip_leads(s: &str, leads: &[&str]) -> String {
    let mut p = s.trim().to_string();
    loop {
        let before = p.clone();
        for l in leads {
            if let Some(r) = p.strip_prefix(l) {
                p = r.trim().to_string();
            }
        }
        if p == before {
            return p;
        }
    }
}

/// A list without its items' details: ", especially crime novels," and
/// ", mostly portraits of her friends" say more of the item before them (and
/// the friends are not the user).
fn without_details(flat: &str) -> String {
    let mut c = flat.to_string();
    for w in [
        ", especially ",
        ", mostly ",
        ", in particular ",
        ", particularly ",
        ", soprattutto ",
        ", in particolare ",
    ] {
        while let Some(i) = c.find(w) {
            let end = c[i + w.len()..]
                .find(',')
                .map(|j| i + w.len() + j)
                .unwrap_or(c.len());
            c.replace_range(i..end, "");
        }
    }
    c
}

/// What a hobby sentence lists: "The user enjoys reading, especially crime
/// novels, and cooking for friends" → reading, cooking. In the hobbies field
/// (`field`), every item of a list is one, with or without a verb ("Chess and
/// cooking"); elsewhere only what follows a hobby verb.
fn hobby_items(clause: &str, field: bool) -> Vec<String> {
    let c = without_details(&flat(clause));
    let lead = HOBBY_LEADS
        .iter()
        .filter_map(|l| has_words(&c, l).map(|i| (i, i + l.len())))
        .min_by_key(|&(i, end)| (i, std::cmp::Reverse(end)));
    // In the hobbies field every item is one, the verb stripped from each
    // ("sings in a choir and likes reading"); elsewhere what follows a verb.
    let start = match lead {
        _ if field => 0,
        Some((_, end)) => end,
        None => return Vec::new(),
    };
    let mut verbs: Vec<&str> = HOBBY_LEADS.to_vec();
    verbs.sort_by_key(|l| std::cmp::Reverse(l.len()));
    let verbs: Vec<String> = verbs.iter().map(|v| format!("{v} ")).collect();
    let verbs: Vec<&str> = verbs.iter().map(String::as_str).collect();
    c[start..]
        .split([',', '/'])
        .flat_map(|p| {
            split_all(
                vec![p.to_string()],
                &[" and ", " as well as ", " or ", " e ", " ed "],
            )
        })
        .map(|p| {
            let mut p = strip_leads(&p, ITEM_LEADS);
            // A verb that is the hobby itself: "sings in a choir" → singing.
            let first = p.split_whitespace().next().unwrap_or("").to_string();
            if let Some((name, _)) = HOBBIES
                .iter()
                .find(|(_, forms)| forms.contains(&first.as_str()) && first.ends_with('s'))
            {
                return name.to_string();
            }
            p = strip_leads(&p, &verbs);
            p = strip_leads(&p, ITEM_LEADS);
            let end = ITEM_ENDS
                .iter()
                .filter_map(|e| p.find(e))
                .min()
                .unwrap_or(p.len());
            // "attends a class once a week", "chess, about twice a month":
            // the item ends where when begins (nothing is left of one that
            // is all when).
            let p = &p[..end];
            as_activity(p[..when_starts(p)].trim_matches(|c: char| !c.is_alphanumeric()))
        })
        .filter(|p| {
            let words = p.split_whitespace().count();
            let first = p.split_whitespace().next().unwrap_or("");
            (1..=4).contains(&words)
                && !says_nothing(p)
                && !says_when(p)
                && !p.contains("yoga")
                && !matches!(
                    p.as_str(),
                    "it" | "them" | "this" | "that" | "sport" | "sports"
                )
                && !matches!(
                    first,
                    "as" | "in"
                        | "like"
                        | "since"
                        | "from"
                        | "for"
                        | "with"
                        | "which"
                        | "who"
                        | "that"
                        | "this"
                        | "come"
                        | "per"
                )
        })
        .collect()
}

/// Where the first frequency phrase of `p` begins, with the "about" or
/// "roughly" before it; the end of `p` when it has none.
fn when_starts(p: &str) -> usize {
    let Some(&(at, _)) = frequencies(p).first() else {
        return p.len();
    };
    let mut start = at;
    while let Some(w) = p[..start].split_whitespace().last() {
        if !matches!(
            w,
            "about" | "around" | "roughly" | "almost" | "nearly" | "circa" | "quasi"
        ) {
            break;
        }
        start = p[..start].trim_end().len() - w.len();
    }
    start
}

/// An item that says when or how, not what: "thursday evenings", a bare
/// "goes", "attends a class" (of what, it does not say). One that opens on
/// a frequency was cut to nothing before it came here.
fn says_when(p: &str) -> bool {
    let first = p.split_whitespace().next().unwrap_or("");
    is_when(p)
        || matches!(p, "goes" | "go" | "does" | "do" | "va" | "fa")
        || (matches!(
            first,
            "attending" | "taking" | "following" | "having" | "doing"
        ) && matches!(
            p.split_whitespace().last(),
            Some("class" | "classes" | "lesson" | "lessons" | "course" | "courses")
        ))
}

/// Parts of the day and the week, in both languages (the days are
/// [`crate::lang::is_weekday`]): an item made of them says when ("on Monday,
/// Wednesday and Friday" split into items), not what.
const WHEN_WORDS: &[&str] = &[
    "weekend",
    "weekends",
    "morning",
    "mornings",
    "afternoon",
    "afternoons",
    "evening",
    "evenings",
    "night",
    "nights",
    "mattina",
    "pomeriggio",
    "sera",
    "weekly",
    "daily",
    "occasionally",
];

fn is_when(item: &str) -> bool {
    item.split_whitespace().all(|w| {
        WHEN_WORDS.contains(&w)
            || crate::lang::is_weekday(w)
            || matches!(w, "on" | "in" | "the" | "and" | "il" | "la")
    })
}

/// An item that opens on a verb the lists do not know, said as the
/// activity: "brews his own beer" → "brewing beer", "restores old
/// furniture" → "restoring old furniture", "goes birdwatching" →
/// "birdwatching". A third-person verb is a first word ending in -s that a
/// possessive, an article or an adjective follows; anything else stays.
fn as_activity(item: &str) -> String {
    let words: Vec<&str> = item.split_whitespace().collect();
    let [first, rest @ ..] = words.as_slice() else {
        return item.to_string();
    };
    if matches!(*first, "goes" | "go" | "went") && rest.first().is_some_and(|w| w.ends_with("ing"))
    {
        return rest.join(" ");
    }
    let objecty = |w: &str| {
        matches!(
            w,
            "his"
                | "her"
                | "their"
                | "own"
                | "a"
                | "an"
                | "the"
                | "old"
                | "vintage"
                | "small"
                | "model"
                | "home"
                | "new"
        )
    };
    let verb = first.len() > 3
        && first.ends_with('s')
        && !first.ends_with("ss")
        && !first.ends_with("ics")
        && rest.first().is_some_and(|w| objecty(w));
    if !verb {
        return item.to_string();
    }
    let stem = if let Some(s) = first.strip_suffix("ies") {
        format!("{s}y")
    } else if ["ches", "shes", "xes", "sses", "oes"]
        .iter()
        .any(|e| first.ends_with(e))
    {
        first[..first.len() - 2].to_string()
    } else {
        first[..first.len() - 1].to_string()
    };
    // "restore" → "restoring", "make" → "making"; "see" stays "seeing".
    let stem = match stem.strip_suffix('e') {
        Some(s) if !s.ends_with('e') => s.to_string(),
        _ => stem,
    };
    let object: Vec<&str> = rest
        .iter()
        .copied()
        .filter(|w| !matches!(*w, "his" | "her" | "their" | "own" | "a" | "an" | "the"))
        .collect();
    let mut out = format!("{stem}ing");
    for w in object {
        out.push(' ');
        out.push_str(w);
    }
    out
}

/// A list item under its stored name: a word of the hobby list in either
/// language is its English name ("lettura" → reading), and so is an item that
/// opens on one ("legge molto", "pottery course"); anything else ("bird
/// photography walks" aside) stays as said.
fn hobby_name(item: &str) -> String {
    // "fare puzzle", "guardare serie tv": the light verb before the thing.
    let item = ["fare ", "guardare ", "doing ", "making "]
        .iter()
        .find_map(|v| item.strip_prefix(v))
        .filter(|rest| HOBBIES.iter().any(|(_, forms)| forms.contains(rest)))
        .unwrap_or(item);
    let first = item.split_whitespace().next().unwrap_or("");
    if let Some(name) = HOBBIES
        .iter()
        .find(|(_, forms)| forms.contains(&item))
        .map(|(name, _)| name.to_string())
        .or_else(|| craft_name(item))
    {
        return name;
    }
    HOBBIES
        .iter()
        .find(|(_, forms)| forms.contains(&first))
        .map(|(name, _)| name.to_string())
        .or_else(|| {
            find_all(HOBBIES, item)
                .into_iter()
                .find(|&(s, e, _)| !HOBBY_WEAK_FORMS.contains(&&item[s..e]))
                .map(|h| h.2.to_string())
        })
        .unwrap_or_else(|| item.to_string())
}

/// A craft said as a verb and what it works on: "restores antique clocks"
/// → "antique clock restoration", "keeping a few hens" → "hen keeping",
/// "colleziona francobolli" → stamp collecting (the thing names the hobby
/// when the lists know it). `None` when the first word is no such verb.
fn craft_name(item: &str) -> Option<String> {
    let mut words = item.split_whitespace();
    let verb = words.next()?;
    let noun = craft_of(verb)?;
    let rest: Vec<&str> = words.collect();
    let object = rest.join(" ");
    // Italian names the thing only ("colleziona francobolli": stamp
    // collecting, even from a weak form); in English the lists' hobby counts
    // only if it is this craft ("restores old motorbikes" is no motorcycling).
    let italian = verb.ends_with('a') || verb.ends_with("are") || verb.ends_with("ere");
    if let Some(&(_, _, name)) = find_all(HOBBIES, &object)
        .iter()
        .find(|h| italian || h.2.ends_with(noun) || CRAFT_HOBBIES.contains(&h.2))
    {
        return Some(name.to_string());
    }
    if italian {
        return None;
    }
    let mut kept: Vec<String> = Vec::new();
    for w in rest {
        if matches!(
            w,
            "for" | "with" | "in" | "at" | "on" | "from" | "to" | "of" | "by" | "when" | "while"
        ) {
            break;
        }
        if matches!(
            w,
            "a" | "an"
                | "the"
                | "some"
                | "few"
                | "several"
                | "her"
                | "his"
                | "their"
                | "own"
                | "old"
                | "little"
                | "small"
        ) {
            continue;
        }
        kept.push(w.to_string());
    }
    if kept.is_empty() {
        return None;
    }
    Some(format!(
        "{} {noun}",
        super::resolve::singular(&kept.join(" "))
    ))
}

/// Hobbies that are a craft themselves: "builds his own furniture" is
/// woodworking, where "restores old motorbikes" is no motorcycling.
const CRAFT_HOBBIES: &[&str] = &[
    "woodworking",
    "ship modelling",
    "model making",
    "beekeeping",
    "viticulture",
    "gardening",
    "pottery",
    "bookbinding",
    "knitting",
    "sewing",
    "jewellery making",
];

/// Craft verbs and the noun of their craft ([`craft_name`]).
const CRAFTS: &[(&[&str], &str)] = &[
    (
        &["restore", "restores", "restoring", "restaura", "restaurare"],
        "restoration",
    ),
    (
        &[
            "repair",
            "repairs",
            "repairing",
            "fixes",
            "fixing",
            "ripara",
            "riparare",
        ],
        "repair",
    ),
    (
        &[
            "build",
            "builds",
            "building",
            "makes",
            "making",
            "costruisce",
            "costruire",
        ],
        "making",
    ),
    (&["keeps", "keeping", "alleva", "allevare"], "keeping"),
    (
        &[
            "collect",
            "collects",
            "collecting",
            "colleziona",
            "collezionare",
        ],
        "collecting",
    ),
    (&["grows", "growing", "coltiva", "coltivare"], "growing"),
    (&["breeds", "breeding"], "breeding"),
    (&["carves", "carving"], "carving"),
    (&["binds", "binding"], "binding"),
    (&["brews", "brewing"], "brewing"),
];

/// The noun of the craft whose verb `word` is ("restores" → restoration).
fn craft_of(word: &str) -> Option<&'static str> {
    CRAFTS
        .iter()
        .find(|(forms, _)| forms.contains(&word))
        .map(|(_, noun)| *noun)
}

/// Whether `name` is a kind of one of `others` said beside it: "rowing"
/// beside "gig rowing", "singing" beside "choir singing".
fn has_kind_among(name: &str, others: &[&str]) -> bool {
    others.iter().any(|o| o.ends_with(&format!(" {name}")))
}

/// A name [`craft_name`] made: the thing, then the craft's noun.
fn craft_made(name: &str) -> bool {
    name.contains(' ')
        && CRAFTS
            .iter()
            .any(|(_, noun)| name.ends_with(&format!(" {noun}")))
}

/// Words that say the hobby is not done: "doesn't knit", "non legge più".
const NEAR_NEGATIONS: &[&str] = &[
    "not", "no", "never", "doesn't", "don't", "didn't", "non", "mai", "nor", "neither",
];

fn hobbies(resolver: &Resolver, clause: &str, field: bool, out: &mut Vec<Fact>) {
    let c = without_details(&flat(clause));
    // "used to paint, but not anymore", "dipingeva, ma non più".
    if about_someone_else(&c) || is_wish(&c) || is_past(&c) {
        return;
    }
    let mut names = Vec::new();
    if !is_negated(&c) || c.contains("also") {
        for item in hobby_items(clause, field) {
            // "he is saving for a trip": a clause of its own, not an item.
            let first = item.split_whitespace().next().unwrap_or("");
            if matches!(first, "is" | "was" | "has" | "had" | "è" | "ha" | "sta") {
                continue;
            }
            names.push(hobby_name(&item));
        }
    }
    // The hobby words themselves, wherever the clause says them ("when she
    // is not training she knits and bakes bread", "oltre a cucinare e
    // leggere"): the list above needs a verb it knows before them. Forms
    // that mean something else too are left to the list.
    for (s, e, name) in find_all(HOBBIES, &c) {
        if HOBBY_WEAK_FORMS.contains(&&c[s..e]) {
            continue;
        }
        // "when she is not training she knits" is a hobby; "has never
        // really enjoyed painting" is not: a negation in the words close
        // before, unless a subject of its own comes between.
        let near: Vec<&str> = c[..s]
            .split_whitespace()
            .rev()
            .take(4)
            .take_while(|w| !matches!(*w, "she" | "he" | "they" | "lei" | "lui"))
            .collect();
        if near.iter().any(|w| NEAR_NEGATIONS.contains(w)) {
            continue;
        }
        // "restores old motorbikes", "colleziona francobolli": the word is
        // what a craft works on, or the craft's verb, named above.
        let crafted = c[..s]
            .split_whitespace()
            .rev()
            .take(3)
            .any(|w| craft_of(w).is_some())
            || craft_of(&c[s..e]).is_some();
        if crafted {
            continue;
        }
        names.push(name.to_string());
    }
    // "sings in a community choir": choir singing, not singing beside it.
    let all = names.clone();
    let all: Vec<&str> = all.iter().map(String::as_str).collect();
    names.retain(|n| !has_kind_among(n, &all));
    for name in names {
        // A sport in a hobby list is filed as a sport by the sports pass
        // ("motorbike restoration" is no sport).
        if is_pose_name(resolver, &name)
            || !craft_made(&name) && !find_all(SPORTS, &name).is_empty()
        {
            continue;
        }
        if !out.iter().any(|f| f.label == "Hobby" && f.name == name) {
            out.push(fact("ENJOYS", "Hobby", &name, Props::new()));
        }
    }
}

/// A sentence without its subject: "The user found the pose hard" → "found
/// the pose hard".
fn gist(sentence: &str) -> String {
    let t = sentence.trim();
    let lower = t.to_lowercase();
    for lead in [
        "the user also ",
        "the user ",
        "user ",
        "he also ",
        "she also ",
        "he ",
        "she ",
        "they ",
        "l'utente ",
        "l’utente ",
        "lui ",
        "lei ",
    ] {
        // Lowercasing may change a byte length: cut the original only
        // where the lead is the same bytes.
        if lower.starts_with(lead) {
            if let Some(rest) = t
                .get(lead.len()..)
                .filter(|_| t.is_char_boundary(lead.len()))
            {
                return rest.trim().trim_end_matches('.').to_string();
            }
        }
    }
    t.trim_end_matches('.').to_string()
}

/// Whether a yoga-experience sentence says the person had none before.
fn no_yoga_before(s: &str) -> bool {
    let l = flat(s);
    // "Apart from the previous session and a few gym classes years ago,
    // the user has not practised yoga": the exception is the experience.
    if [
        "apart from",
        "except for",
        "other than",
        "besides",
        "a parte",
        "tranne",
        "oltre a",
        "oltre alla",
        "oltre al",
    ]
    .iter()
    .any(|w| has_words(&l, w).is_some())
    {
        return false;
    }
    [
        "never",
        "no experience",
        "no prior",
        "no previous",
        "first time",
        "first experience",
        "new to yoga",
        "not practiced",
        "not practised",
        "hasn't",
        "has not",
        "had not",
        "hadn't",
        "mai",
        "nessuna esperienza",
        "prima volta",
        "non aveva",
        "non ha mai",
        "nuovo allo yoga",
        "nuova allo yoga",
    ]
    .iter()
    .any(|w| has_words(&l, w).is_some())
}

fn yoga(sentence: &str, out: &mut Vec<Fact>) {
    if out.iter().any(|f| f.label == "YogaExperience") {
        return;
    }
    let mut props = Props::new();
    props.insert("before".into(), json!(!no_yoga_before(sentence)));
    out.push(fact(
        "HAS_YOGA_EXPERIENCE",
        "YogaExperience",
        &gist(sentence),
        props,
    ));
}

/// The body part a difficulty names: one in brackets first (the paper's
/// "(left wrist)"), then a sided one ("the back of his left leg" is the
/// left leg), then the first.
fn body_part(text: &str) -> Option<&'static str> {
    let l = text.to_lowercase();
    if let Some(inner) = l
        .find('(')
        .and_then(|i| l[i + 1..].find(')').map(|j| &l[i + 1..i + 1 + j]))
    {
        if let Some((_, _, p)) = find_all(BODY, inner).first() {
            return Some(p);
        }
    }
    let hits = find_all(BODY, &flat(text));
    hits.iter()
        .find(|h| h.2.starts_with("left") || h.2.starts_with("right"))
        .or(hits.first())
        .map(|h| h.2)
}

/// Difficulties in a sentence: the units that name a difficulty, or a pose
/// or body part beside one. A sentence about one pose is one difficulty
/// (its joint the first named: "felt pain in the right shoulder while
/// raising the arms in the cactus pose"); one about several poses gives one
/// per pose ("trouble with balance in the tree pose, and her left knee gave
/// her pain in the flamingo pose").
fn difficulties(resolver: &Resolver, sentence: &str, field: bool, out: &mut Vec<Fact>) {
    let hard_sentence = field || is_difficulty(sentence);
    let mut kept: Vec<(Option<String>, Option<&'static str>, String)> = Vec::new();
    for u in units(sentence) {
        let fu = flat(&u);
        let pose = mentions_pose(resolver, &fu);
        let part = body_part(&u);
        if !(is_difficulty(&u) || (hard_sentence && (pose.is_some() || part.is_some()))) {
            continue;
        }
        if any_of(
            &fu,
            &[
                "eseguite bene",
                "performed well",
                "no difficulty",
                "no difficulties",
            ],
        ) {
            continue;
        }
        kept.push((pose, part, u));
    }
    if kept.is_empty() {
        if !field {
            return;
        }
        kept.push((
            mentions_pose(resolver, &flat(sentence)),
            body_part(sentence),
            sentence.into(),
        ));
    }
    let mut poses: Vec<String> = Vec::new();
    for p in kept.iter().filter_map(|k| k.0.clone()) {
        if !poses.contains(&p) {
            poses.push(p);
        }
    }
    let mut groups: Vec<(Option<String>, Option<&'static str>, String)> = Vec::new();
    if poses.len() <= 1 {
        let part = kept.iter().find_map(|k| k.1);
        groups.push((poses.pop(), part, kept[0].2.clone()));
    } else {
        // A unit without a pose lends its body part to the next one with a pose.
        let mut pending: Option<&'static str> = None;
        for (pose, part, text) in kept {
            match pose {
                None => pending = pending.or(part),
                Some(p) => match groups.iter_mut().find(|g| g.0.as_deref() == Some(&p)) {
                    Some(g) => g.1 = g.1.or(part).or(pending.take()),
                    None => groups.push((Some(p), part.or(pending.take()), text)),
                },
            }
        }
    }
    for (pose, part, text) in groups {
        let mut props = Props::new();
        if let Some(p) = pose {
            props.insert("pose".into(), json!(p));
        }
        if let Some(j) = part {
            props.insert("joint".into(), json!(j));
        }
        out.push(fact("FINDS_HARD", "Difficulty", &gist(&text), props));
    }
}

/// Pieces of feedback in a sentence: "fun but tiring" is one, "appreciated
/// the corrections, but she would prefer a slower pace" two.
fn feedback_units(sentence: &str) -> Vec<String> {
    let mut parts = split_all(
        vec![sentence.to_string()],
        &[", although ", " although ", ", though ", " and said ", "; "],
    );
    for sep in [", but ", " but ", ", ma ", " ma ", " però "] {
        parts = parts
            .into_iter()
            .flat_map(|p| {
                let mut out: Vec<String> = Vec::new();
                for (i, piece) in p.split(sep).enumerate() {
                    let starts_anew = piece.split_whitespace().next().is_some_and(|w| {
                        matches!(
                            w.to_lowercase().as_str(),
                            "she"
                                | "he"
                                | "they"
                                | "it"
                                | "would"
                                | "found"
                                | "the"
                                | "l'utente"
                                | "vorrebbe"
                                | "ha"
                                | "asked"
                                | "said"
                        )
                    });
                    match out.last_mut() {
                        Some(last) if i > 0 && !starts_anew => {
                            last.push_str(sep);
                            last.push_str(piece);
                        }
                        _ => out.push(piece.to_string()),
                    }
                }
                out
            })
            .collect();
    }
    parts
        .into_iter()
        .map(|p| p.trim().trim_matches(',').trim().to_string())
        .filter(|p| !p.is_empty())
        .collect()
}

fn feedback(resolver: &Resolver, sentence: &str, out: &mut Vec<Fact>) {
    for u in feedback_units(sentence) {
        let fu = flat(&u);
        // "would like to try climbing" is a wish about a sport, not feedback.
        if is_wish(&fu) && !find_all(SPORTS, &fu).is_empty() {
            continue;
        }
        let _ = resolver;
        out.push(fact("GAVE_FEEDBACK", "Feedback", &gist(&u), Props::new()));
    }
}

fn is_difficulty(text: &str) -> bool {
    let c = flat(text);
    any_of(
        &c,
        &[
            "struggled",
            "struggle",
            "struggles",
            "difficulty",
            "difficulties",
            "difficult",
            "hard time",
            "trouble",
            "troubled",
            "hard",
            "harder",
            "challenging",
            "pain",
            "painful",
            "hurt",
            "hurts",
            "ached",
            "aches",
            "sore",
            "stiff",
            "tight",
            "tense",
            "tension",
            "wobbled",
            "wobbly",
            "unstable",
            "could not",
            "couldn't",
            "unable",
            "several attempts",
            "lost her balance",
            "lost his balance",
            "bothered",
            "problem",
            "problems",
            "fatica",
            "faticato",
            "difficoltà",
            "difficile",
            "dolore",
            "problemi",
            "fastidio",
            "rigido",
            "rigida",
            "tensione",
            "non riusciva",
            "instabile",
            // fresh2's kinds, in general words.
            "tightness",
            "strain",
            "strained",
            "twinge",
            "did not reach",
            "didn't reach",
            "could not reach",
            "lost balance",
            "lost their balance",
            "faticava",
            "faticavano",
            "perso l'equilibrio",
            "fa male",
            "faceva male",
            "ha fatto male",
            "hanno fatto male",
            "tirava",
        ],
    )
}

fn is_feedback(text: &str) -> bool {
    let c = flat(text);
    any_of(
        &c,
        &[
            "feedback",
            "enjoyed",
            "liked the session",
            "found the session",
            "said the session",
            "the session was",
            "the session felt",
            "described the session",
            "thanked",
            "asked for",
            "asked the robot",
            "asked whether",
            "asked if",
            "would prefer",
            "would like more",
            "would like the",
            "would like to come back",
            "would like to do it again",
            "come back",
            "next time",
            "appreciated",
            "complaint",
            "complained",
            "too short",
            "too long",
            "too fast",
            "too slow",
            "fun",
            "relaxing",
            "enjoyable",
            "patient",
            "friendly",
            "confident",
            "piaciuta",
            "piaciuto",
            "divertente",
            "rilassante",
            "ha ringraziato",
            "vorrebbe",
            "ha detto",
            "ha chiesto",
            "ha trovato",
            "ha apprezzato",
        ],
    )
}

/// "Not explicitly mentioned, though she did say she competed in
/// gymnastics until 2010": the value given after the no-value phrase.
fn said_after_nothing(sentence: &str) -> Option<String> {
    let lower = sentence.to_lowercase();
    [
        ", though ",
        ", but ",
        ", however, ",
        ", however ",
        ", although ",
        "; however, ",
        ", ma ",
        ", però ",
        ", anche se ",
    ]
    .iter()
    .filter_map(|sep| lower.find(sep).map(|i| (i, sep.len())))
    .min()
    .filter(|&(i, _)| sentence.get(..i).is_some_and(says_nothing))
    .and_then(|(i, n)| sentence.get(i + n..).map(|r| r.trim().to_string()))
    .filter(|rest| !rest.is_empty() && !says_nothing(rest))
}

/// What to do with a labelled field's text, sentence by sentence.
fn file(resolver: &Resolver, key: &str, text: &str, out: &mut Vec<Fact>) {
    for s in sentences(text) {
        let s = match said_after_nothing(&s) {
            Some(rest) => rest,
            None if says_nothing(&s) => continue,
            None => s,
        };
        match key {
            "current_sports" | "past_sports" => {
                for c in clauses(&s) {
                    if find_all(SPORTS, &flat(&c)).is_empty() {
                        // A hobby said in the sports field is kept as one.
                        if key == "current_sports" {
                            hobbies(resolver, &c, false, out);
                        }
                        continue;
                    }
                    sports(resolver, &c, key == "past_sports", out);
                }
            }
            "hobbies" => {
                let cs = clauses(&s);
                for (i, c) in cs.iter().enumerate() {
                    // "Dipingeva, ma non più": the marker is a clause of its own.
                    let then_past = cs
                        .get(i + 1)
                        .is_some_and(|n| n.split_whitespace().count() <= 3 && is_past(&flat(n)));
                    if !then_past {
                        hobbies(resolver, c, true, out);
                    }
                }
            }
            "yoga_experience" => yoga(&s, out),
            "difficulties" => difficulties(resolver, &s, true, out),
            "feedback" => feedback(resolver, &s, out),
            _ => {}
        }
    }
}

/// A narrative sentence, filed by its words: a training sentence gives
/// difficulties or feedback; otherwise each clause may name yoga experience,
/// sports and hobbies at once ("she likes reading, and practices yoga at home").
fn narrate(resolver: &Resolver, sentence: &str, out: &mut Vec<Fact>) {
    for c in clauses(sentence) {
        let fc = flat(&c);
        if fc.contains("yoga")
            && any_of(
                &fc,
                &[
                    "before",
                    "never",
                    "experience",
                    "experienced",
                    "classes",
                    "class",
                    "tried",
                    "practiced",
                    "practised",
                    "practices",
                    "practises",
                    "practice",
                    "first time",
                    "new to",
                    "mai",
                    "esperienza",
                    "prima",
                    "lezioni",
                    "praticato",
                    "pratica",
                    "years",
                    "anni",
                    "done",
                    "course",
                    "corso",
                    // "has followed a few yoga videos at home".
                    "videos",
                    "video",
                    "app",
                    "followed",
                    "seguito",
                ],
            )
        {
            yoga(&c, out);
        }
    }
    let about_session = any_of(
        &flat(sentence),
        &["the session", "la sessione", "this session"],
    );
    if is_difficulty(sentence) && !(about_session && is_feedback(sentence)) {
        let before = out.len();
        difficulties(resolver, sentence, false, out);
        // The sentence's other units may still be feedback ("…, although
        // she found the voice robotic").
        if out.len() > before {
            for u in feedback_units(sentence) {
                if is_feedback(&u) && !is_difficulty(&u) {
                    feedback(resolver, &u, out);
                }
            }
            return;
        }
    }
    if is_feedback(sentence) && !is_wish_about_sport(sentence) {
        feedback(resolver, sentence, out);
        return;
    }
    for c in clauses(sentence) {
        sports(resolver, &c, false, out);
        hobbies(resolver, &c, false, out);
    }
}

fn is_wish_about_sport(sentence: &str) -> bool {
    let f = flat(sentence);
    is_wish(&f) && !find_all(SPORTS, &f).is_empty() && !f.contains("session")
}

/// Every fact the summary's prose states, by code.
pub fn facts(summary: &PaperSummary, resolver: &Resolver) -> Vec<Fact> {
    let mut out = Vec::new();
    for (key, text) in &summary.fields {
        file(resolver, key, text, &mut out);
    }
    for s in sentences(&summary.prose) {
        if !says_nothing(&s) {
            narrate(resolver, &s, &mut out);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::memory::dataset::paper;

    fn names(f: &[Fact], label: &str) -> Vec<String> {
        f.iter()
            .filter(|f| f.label == label)
            .map(|f| f.name.clone())
            .collect()
    }

    #[test]
    fn sports_keep_their_own_frequency_and_poses_are_never_sports() {
        let r = Resolver::new(&crate::trainer::PoseLibrary::embedded());
        let mut out = Vec::new();
        file(
            &r,
            "current_sports",
            "The user plays tennis twice a week and goes swimming on Sundays. \
             The user practiced the 'fenicottero' pose. Her husband plays golf. \
             She would like to try climbing.",
            &mut out,
        );
        assert_eq!(names(&out, "Sport"), ["tennis", "swimming"]);
        assert_eq!(out[0].props["frequency"], json!("twice a week"));
        assert_eq!(out[1].props["frequency"], json!("on sundays"));
        let mut out = Vec::new();
        file(
            &r,
            "current_sports",
            "L'utente nuota ogni martedì e gioca a calcetto.",
            &mut out,
        );
        assert_eq!(names(&out, "Sport"), ["swimming", "football"]);
        assert_eq!(out[0].props["frequency"], json!("ogni martedì"));
    }

    #[test]
    fn crafts_are_named_by_what_they_work_on() {
        let r = Resolver::default();
        let mut out = Vec::new();
        file(
            &r,
            "hobbies",
            "The user restores old motorbikes and keeps a few chickens. L'utente colleziona francobolli.",
            &mut out,
        );
        assert_eq!(
            names(&out, "Hobby"),
            [
                "motorbike restoration",
                "chicken keeping",
                "stamp collecting"
            ]
        );
    }

    /// fresh3's shapes, in other words: a kind of a sport or hobby said
    /// beside it, a sport's place after its name, an agent noun.
    #[test]
    fn kinds_places_and_agent_nouns() {
        let r = Resolver::new(&crate::trainer::PoseLibrary::embedded());
        let mut out = Vec::new();
        file(
            &r,
            "current_sports",
            "She rows in a pilot gig crew on Fridays, does wild swimming in the summer and goes to a bouldering gym.",
            &mut out,
        );
        assert_eq!(
            names(&out, "Sport"),
            ["gig rowing", "open-water swimming", "climbing"]
        );
        let mut out = Vec::new();
        file(
            &r,
            "hobbies",
            "He is a keen amateur astronomer and sings in the church choir.",
            &mut out,
        );
        assert_eq!(names(&out, "Hobby"), ["astronomy", "choir singing"]);
    }

    #[test]
    fn past_sports_and_no_sport() {
        let r = Resolver::default();
        let mut out = Vec::new();
        file(
            &r,
            "current_sports",
            "The user does not practice sports extensively. He used to play volleyball in high school.",
            &mut out,
        );
        assert_eq!(names(&out, "Sport"), ["volleyball"]);
        assert_eq!(out[0].props["current"], json!(false));
    }

    #[test]
    fn hobbies_are_listed_after_their_verb() {
        let r = Resolver::default();
        let mut out = Vec::new();
        file(
            &r,
            "hobbies",
            "The user enjoys reading fantasy novels, cooking and playing the guitar in her free time.",
            &mut out,
        );
        assert_eq!(names(&out, "Hobby"), ["reading", "cooking", "guitar"]);
        // No verb the list knows: the hobby words themselves.
        for (text, want) in [
            (
                "When she is not training she knits and bakes bread.",
                &["knitting", "baking"][..],
            ),
            (
                "The user paints murals and does photography.",
                &["painting", "photography"],
            ),
            (
                "Oltre a cucinare e leggere, ha iniziato a dedicarsi alla fotografia.",
                &["cooking", "reading", "photography"],
            ),
            (
                "He does not knit any more, but he still does woodworking.",
                &["woodworking"],
            ),
        ] {
            let mut out = Vec::new();
            narrate(&r, text, &mut out);
            assert_eq!(names(&out, "Hobby"), want, "{text}");
        }
        let mut out = Vec::new();
        file(
            &r,
            "hobbies",
            "Le piace la lettura e il giardinaggio.",
            &mut out,
        );
        assert_eq!(names(&out, "Hobby"), ["reading", "gardening"]);
    }

    #[test]
    fn difficulties_name_their_pose_and_joint() {
        let r = Resolver::new(&crate::trainer::PoseLibrary::embedded());
        let s = paper::read(
            "5) Particular difficulties encountered by the user: The user had trouble with the \"granchio\" pose, especially the left wrist.\n\
             4) User experience with yoga: The user has never practiced yoga before.\n\
             - User Name: A B\n",
        )
        .unwrap();
        let f = facts(&s, &r);
        let d = f.iter().find(|f| f.label == "Difficulty").unwrap();
        assert_eq!(d.props["pose"], json!("granchio"));
        assert_eq!(d.props["joint"], json!("left wrist"));
        let y = f.iter().find(|f| f.label == "YogaExperience").unwrap();
        assert_eq!(y.props["before"], json!(false));
    }

    #[test]
    fn narrative_clauses_are_filed_by_their_words() {
        let r = Resolver::new(&crate::trainer::PoseLibrary::embedded());
        let s = paper::read(
            "Maria is a retired teacher who goes hiking every weekend and loves painting. \
             She had tried yoga a few times before. She struggled with balance in the tree pose. \
             She found the session relaxing.\n\n\
             The user's most important information is:\n- User Name: Maria Neri\n- Training Level: Beginner\n",
        )
        .unwrap();
        let f = facts(&s, &r);
        assert_eq!(names(&f, "Sport"), ["hiking"]);
        assert_eq!(names(&f, "Hobby"), ["painting"]);
        assert_eq!(f.iter().filter(|f| f.label == "Difficulty").count(), 1);
        assert_eq!(f.iter().filter(|f| f.label == "Feedback").count(), 1);
        let y = f.iter().find(|f| f.label == "YogaExperience").unwrap();
        assert_eq!(y.props["before"], json!(true));
    }

    /// fresh2's shapes, in other words: verbs the lists do not know said as
    /// the activity, when split from what, "non … più", an exception that
    /// is the experience, two difficulties joined by "and".
    #[test]
    fn unknown_verbs_when_and_exceptions_are_read() {
        let r = Resolver::new(&crate::trainer::PoseLibrary::embedded());
        let mut out = Vec::new();
        file(
            &r,
            "hobbies",
            "The user restores vintage typewriters, goes geocaching and attends a class \
             once a week; she plays cards on Monday, Wednesday and Friday.",
            &mut out,
        );
        let h = names(&out, "Hobby");
        assert!(
            h.contains(&"vintage typewriter restoration".to_string()),
            "{h:?}"
        );
        assert!(h.contains(&"geocaching".to_string()), "{h:?}");
        let mut more = Vec::new();
        file(&r, "hobbies", "Chess, about twice a month.", &mut more);
        assert_eq!(names(&more, "Hobby"), ["chess"]);
        for bad in ["attending class", "wednesday", "friday", "once a week"] {
            assert!(!h.iter().any(|x| x.contains(bad)), "{bad} in {h:?}");
        }
        let mut out = Vec::new();
        file(
            &r,
            "current_sports",
            "L'utente ha detto di non giocare più a tennis da un anno.",
            &mut out,
        );
        let t = out.iter().find(|f| f.name == "tennis").expect("tennis");
        assert_eq!(t.props["current"], json!(false));
        let mut out = Vec::new();
        file(
            &r,
            "yoga_experience",
            "Apart from two classes on holiday, the user has not done yoga.",
            &mut out,
        );
        let y = out.iter().find(|f| f.label == "YogaExperience").unwrap();
        assert_eq!(y.props["before"], json!(true));
        let mut out = Vec::new();
        file(
            &r,
            "difficulties",
            "The user felt a pull in her left calf in the 'albero' and could not keep \
             her back straight in the 'sedia'.",
            &mut out,
        );
        assert_eq!(out.iter().filter(|f| f.label == "Difficulty").count(), 2);
    }
}

//! Sports, hobbies, body parts and the original library's poses, in English
//! and Italian, each with the one English name it is stored under: a lab's
//! Italian summaries say "nuoto" where the English ones say "swimming", and a
//! question about swimmers must count both.

/// `(stored name, forms)`: the forms as lowercase words, longest first
/// within a line so "table tennis" wins over "tennis".
pub const SPORTS: &[(&str, &[&str])] = &[
    (
        "table tennis",
        &[
            "table tennis",
            "ping pong",
            "ping-pong",
            "tennistavolo",
            "tennis tavolo",
        ],
    ),
    ("beach volleyball", &["beach volleyball", "beach volley"]),
    ("water polo", &["water polo", "pallanuoto"]),
    ("martial arts", &["martial arts", "arti marziali"]),
    (
        "horse riding",
        &["horse riding", "horseback riding", "equitazione", "cavallo"],
    ),
    ("nordic walking", &["nordic walking"]),
    (
        "mountain biking",
        &["mountain biking", "mountain bike", "mtb"],
    ),
    (
        "weightlifting",
        &[
            "weightlifting",
            "weight lifting",
            "weight training",
            "sollevamento pesi",
            "pesistica",
        ],
    ),
    (
        "swimming",
        &[
            "swimming", "swimmer", "swims", "swim", "swam", "nuoto", "nuotare", "nuota", "nuotava",
        ],
    ),
    ("tennis", &["tennis"]),
    ("padel", &["padel"]),
    ("squash", &["squash"]),
    ("badminton", &["badminton"]),
    (
        "running",
        &[
            "running",
            "runner",
            "runs",
            "jogging",
            "jogs",
            "jog",
            "marathons",
            "marathon",
            "corsa",
            "correre",
            "corre",
            "correva",
            "podismo",
            "maratona",
        ],
    ),
    (
        "cycling",
        &[
            "cycling",
            "cyclist",
            "cycles",
            "biking",
            "bicycle",
            "bike",
            "ciclismo",
            "bicicletta",
            "bici",
        ],
    ),
    (
        "football",
        &["football", "soccer", "calcio", "calcetto", "futsal"],
    ),
    ("basketball", &["basketball", "pallacanestro", "basket"]),
    ("volleyball", &["volleyball", "pallavolo"]),
    ("golf", &["golf", "golfer"]),
    ("rugby", &["rugby"]),
    ("baseball", &["baseball"]),
    ("cricket", &["cricket"]),
    ("hockey", &["hockey"]),
    ("handball", &["handball", "pallamano"]),
    (
        "climbing",
        &[
            "climbing",
            "climber",
            "climbs",
            "climb",
            "bouldering",
            "arrampicata",
            "scalata",
        ],
    ),
    (
        "hiking",
        &[
            "hiking",
            "hikes",
            "hike",
            "trekking",
            "escursionismo",
            "escursioni",
            "escursione",
        ],
    ),
    ("skiing", &["skiing", "skier", "skis", "ski", "sci"]),
    ("snowboarding", &["snowboarding", "snowboard"]),
    ("ballet", &["ballet", "danza classica"]),
    (
        "dancing",
        &[
            "dancing", "dancer", "dances", "dance", "danza", "ballo", "ballare", "salsa", "tango",
        ],
    ),
    ("boxing", &["boxing", "boxed", "boxe", "pugilato"]),
    ("netball", &["netball"]),
    ("kickboxing", &["kickboxing"]),
    ("karate", &["karate"]),
    ("judo", &["judo"]),
    ("taekwondo", &["taekwondo"]),
    ("fencing", &["fencing", "scherma"]),
    ("rowing", &["rowing", "canottaggio"]),
    (
        "kayaking",
        &["kayaking", "kayak", "canoeing", "canoe", "canoa"],
    ),
    ("sailing", &["sailing", "vela"]),
    ("surfing", &["surfing", "surf"]),
    ("skating", &["skating", "pattinaggio"]),
    ("athletics", &["athletics", "track and field", "atletica"]),
    (
        "gymnastics",
        &["gymnastics", "ginnastica artistica", "ginnastica"],
    ),
    ("pilates", &["pilates"]),
    ("zumba", &["zumba"]),
    ("aerobics", &["aerobics", "aerobica"]),
    ("spinning", &["spinning"]),
    ("crossfit", &["crossfit"]),
    ("triathlon", &["triathlon"]),
    ("tai chi", &["tai chi"]),
    ("archery", &["archery", "tiro con l'arco"]),
    ("gym", &["gym", "palestra", "fitness"]),
    ("walking", &["walking", "camminata", "camminare"]),
];

/// Hobbies and interests whose Italian words differ from the English.
pub const HOBBIES: &[(&str, &[&str])] = &[
    (
        "reading",
        &[
            "reading", "reads", "read", "lettura", "leggere", "legge", "libri",
        ],
    ),
    (
        "cooking",
        &[
            "cooking",
            "cooks",
            "cook",
            "cucina",
            "cucinare",
            "cucinando",
        ],
    ),
    (
        "baking",
        &["baking", "bakes", "bake", "fare dolci", "fa dolci"],
    ),
    (
        "gardening",
        &[
            "gardening",
            "gardens",
            "giardinaggio",
            "giardino",
            "orto",
            "vegetable garden",
            "allotment",
            "grows",
            "coltiva",
        ],
    ),
    (
        "painting",
        &[
            "painting",
            "paints",
            "paint",
            "watercolours",
            "watercolour",
            "watercolors",
            "watercolor",
            "pittura",
            "dipingere",
            "dipinge",
        ],
    ),
    (
        "drawing",
        &[
            "drawing",
            "draws",
            "sketching",
            "disegno",
            "disegnare",
            "disegna",
        ],
    ),
    (
        "photography",
        &[
            "photography",
            "photographs",
            "fotografia",
            "fotografare",
            "fotografa",
            "foto",
        ],
    ),
    ("music", &["music", "musica"]),
    ("guitar", &["guitar", "chitarra"]),
    ("piano", &["piano", "pianoforte"]),
    (
        "singing",
        &[
            "singing", "sings", "sing", "choir", "canto", "cantare", "canta", "coro",
        ],
    ),
    (
        "travelling",
        &[
            "travelling",
            "traveling",
            "travels",
            "travel",
            "viaggiare",
            "viaggi",
        ],
    ),
    ("chess", &["chess", "scacchi"]),
    ("board games", &["board games", "giochi da tavolo"]),
    ("video games", &["video games", "videogames", "videogiochi"]),
    (
        "knitting",
        &[
            "knitting",
            "knits",
            "knit",
            "lavoro a maglia",
            "lavora a maglia",
            "maglia",
            "uncinetto",
            "crochet",
        ],
    ),
    ("sewing", &["sewing", "sews", "cucito", "cucire"]),
    ("pottery", &["pottery", "ceramics", "ceramica"]),
    (
        "woodworking",
        &["woodworking", "woodwork", "carpentry", "falegnameria"],
    ),
    ("writing", &["writing", "scrittura", "scrivere"]),
    ("films", &["films", "movies", "cinema", "film"]),
    ("theatre", &["theatre", "theater", "teatro"]),
    ("fishing", &["fishing", "pesca"]),
    (
        "volunteering",
        &["volunteering", "volunteers", "volontariato"],
    ),
    (
        "birdwatching",
        &["birdwatching", "bird watching", "birdwatcher"],
    ),
    ("meditation", &["meditation", "meditazione"]),
];

/// Hobby forms that also mean something else ("cucina" is a kitchen, "piano"
/// slowly, "read" about the poses): they name a hobby in a list, never alone
/// in a sentence that is scanned for hobbies.
pub const HOBBY_WEAK_FORMS: &[&str] = &[
    "read",
    "cook",
    "bake",
    "paint",
    "sing",
    "travel",
    "knit",
    "cucina",
    "piano",
    "canto",
    "canta",
    "foto",
    "film",
    "cinema",
    "giardino",
    "libri",
    "legge",
    "maglia",
    "music",
    "musica",
    "pesca",
    "grows",
    "coltiva",
    "disegno",
    "coro",
    "viaggi",
    "fotografa",
];

/// Body parts and joints as the summaries name them, each with its stored
/// English name. Sided forms come first so "left wrist" wins over "wrist".
pub const BODY: &[(&str, &[&str])] = &[
    ("left wrist", &["left wrist", "polso sinistro"]),
    ("right wrist", &["right wrist", "polso destro"]),
    ("left elbow", &["left elbow", "gomito sinistro"]),
    ("right elbow", &["right elbow", "gomito destro"]),
    ("left shoulder", &["left shoulder", "spalla sinistra"]),
    ("right shoulder", &["right shoulder", "spalla destra"]),
    ("left knee", &["left knee", "ginocchio sinistro"]),
    ("right knee", &["right knee", "ginocchio destro"]),
    ("left arm", &["left arm", "braccio sinistro"]),
    ("right arm", &["right arm", "braccio destro"]),
    ("left leg", &["left leg", "gamba sinistra"]),
    ("right leg", &["right leg", "gamba destra"]),
    ("left hip", &["left hip", "anca sinistra"]),
    ("right hip", &["right hip", "anca destra"]),
    ("balance", &["balance", "balancing", "equilibrio"]),
    ("lower back", &["lower back", "parte bassa della schiena"]),
    ("back", &["back", "schiena"]),
    ("neck", &["neck", "collo"]),
    ("wrists", &["wrists", "polsi"]),
    ("wrist", &["wrist", "polso"]),
    ("knees", &["knees", "ginocchia"]),
    ("knee", &["knee", "ginocchio"]),
    ("shoulders", &["shoulders", "spalle"]),
    ("shoulder", &["shoulder", "spalla"]),
    ("elbows", &["elbows", "gomiti"]),
    ("elbow", &["elbow", "gomito"]),
    ("arms", &["arms", "braccia"]),
    ("arm", &["arm", "braccio"]),
    ("legs", &["legs", "gambe"]),
    ("leg", &["leg", "gamba"]),
    ("hips", &["hips", "anche"]),
    ("left ankle", &["left ankle", "caviglia sinistra"]),
    ("right ankle", &["right ankle", "caviglia destra"]),
    ("ankle", &["ankles", "ankle", "caviglia", "caviglie"]),
    ("core", &["core", "addominali"]),
];

/// The original system's library (Italian name, English name, level): its
/// names are poses wherever they appear, never a sport or a hobby.
pub const PAPER_POSES: &[(&str, &str, u8)] = &[
    ("aeroplano", "airplane", 1),
    ("granchio", "crab", 1),
    ("guerriero", "warrior", 1),
    ("albero", "tree", 2),
    ("fenicottero", "flamingo", 2),
    ("lottatore", "wrestler", 2),
    ("cactus", "cactus", 3),
    ("ruota", "wheel", 3),
    ("triangolo", "triangle", 3),
];

/// The original library's entry for `name` (either language).
pub fn paper_pose(name: &str) -> Option<(&'static str, &'static str, u8)> {
    let n = name.trim().to_lowercase();
    let n = n.trim_end_matches(" pose").trim();
    PAPER_POSES
        .iter()
        .find(|(it, en, _)| *it == n || *en == n)
        .copied()
}

/// Whether `text` holds `form` as whole words.
pub fn has_words(text: &str, form: &str) -> Option<usize> {
    let mut start = 0;
    while let Some(i) = text[start..].find(form) {
        let at = start + i;
        let before = text[..at].chars().next_back();
        let after = text[at + form.len()..].chars().next();
        let edge = |c: Option<char>| c.is_none_or(|c| !c.is_alphanumeric());
        if edge(before) && edge(after) {
            return Some(at);
        }
        start = at + form.len().max(1);
        while !text.is_char_boundary(start) {
            start += 1;
        }
    }
    None
}

/// Every entry of `table` found in `text` (lowercase), with where its form
/// starts, in the order they appear; a form inside a longer one found
/// already is not found again.
pub fn find_all(
    table: &[(&'static str, &[&str])],
    text: &str,
) -> Vec<(usize, usize, &'static str)> {
    let mut hits: Vec<(usize, usize, &'static str)> = Vec::new();
    for (name, forms) in table {
        let mut forms: Vec<&str> = forms.to_vec();
        forms.sort_by_key(|f| std::cmp::Reverse(f.len()));
        for f in forms {
            let mut from = 0;
            while let Some(i) = has_words(&text[from..], f) {
                let (s, e) = (from + i, from + i + f.len());
                if !hits.iter().any(|&(hs, he, _)| s < he && hs < e) {
                    hits.push((s, e, name));
                }
                from = e;
            }
        }
    }
    hits.sort();
    let mut seen = Vec::new();
    hits.retain(|h| {
        let new = !seen.contains(&h.2);
        seen.push(h.2);
        new
    });
    hits
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn longer_forms_win_and_words_are_whole() {
        let hits = find_all(SPORTS, "plays table tennis and tennis, and ski");
        let names: Vec<&str> = hits.iter().map(|h| h.2).collect();
        assert_eq!(names, ["table tennis", "tennis", "skiing"]);
        assert!(find_all(SPORTS, "the skin of a sciatore").is_empty());
        assert_eq!(find_all(BODY, "il polso sinistro")[0].2, "left wrist");
        assert_eq!(
            paper_pose("Fenicottero pose").map(|p| p.1),
            Some("flamingo")
        );
    }
}

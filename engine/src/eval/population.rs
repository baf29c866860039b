//! Population questions: counts with lists, co-occurrence, comparisons,
//! per-level success and failure, hardest pose, best performer, each with
//! ground truth computed from the bios and the recorded sessions.

use super::questions::{list, Question, Scope};
use super::rng::Rng;
use super::truth::{Record, Truth};
use std::collections::{BTreeMap, BTreeSet};

/// Items shared by at least two people, most shared first, then by name.
fn shared(by_person: &BTreeMap<String, BTreeSet<String>>) -> Vec<(String, Vec<String>)> {
    let mut who: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (p, items) in by_person {
        for i in items {
            who.entry(i.clone()).or_default().push(p.clone());
        }
    }
    let mut v: Vec<(String, Vec<String>)> = who.into_iter().filter(|(_, p)| p.len() >= 2).collect();
    v.sort_by(|a, b| b.1.len().cmp(&a.1.len()).then(a.0.cmp(&b.0)));
    v
}

/// Population questions, at least 30 for the shipped users; `seed` picks the
/// pairs for co-occurrence and comparison questions.
pub fn population_questions(records: &[Record], seed: u64) -> Vec<Question> {
    let mut out: Vec<Question> = Vec::new();
    let mut q = |category: &str, question: String, truth: Truth| {
        let id = format!(
            "population:{category}:{}",
            out.iter().filter(|x| x.category == category).count() + 1
        );
        out.push(Question {
            id,
            scope: Scope::Population,
            category: category.into(),
            user: None,
            question,
            reference: truth.render(),
            truth,
        });
    };
    let names: BTreeSet<String> = records.iter().map(|r| r.name.clone()).collect();
    let sports: BTreeMap<String, BTreeSet<String>> = records
        .iter()
        .map(|r| {
            (
                r.name.clone(),
                r.bio.sports.iter().map(|s| s.name.clone()).collect(),
            )
        })
        .collect();
    let interests: BTreeMap<String, BTreeSet<String>> = records
        .iter()
        .map(|r| (r.name.clone(), r.bio.interests.iter().cloned().collect()))
        .collect();
    let count = |names: Vec<String>| Truth::Count {
        n: names.len(),
        names,
    };
    let shared_sports = shared(&sports);
    for (s, who) in shared_sports.iter().take(6) {
        q(
            "count_sport",
            format!("How many people practise {s}? List them."),
            count(who.clone()),
        );
    }
    let shared_interests = shared(&interests);
    for (i, who) in shared_interests.iter().take(6) {
        q(
            "count_interest",
            format!("How many people are interested in {i}? List them."),
            count(who.clone()),
        );
    }
    for l in 1..=3u8 {
        let who: Vec<String> = records
            .iter()
            .filter(|r| r.level == Some(l))
            .map(|r| r.name.clone())
            .collect();
        q(
            "count_level",
            format!("How many people trained at level {l}? List them."),
            count(who),
        );
    }
    let tried: Vec<&Record> = records.iter().filter(|r| !r.attempts.is_empty()).collect();
    q(
        "count_all_completed",
        "How many people completed every pose they tried? List them.".into(),
        count(
            tried
                .iter()
                .filter(|r| r.failed().is_empty())
                .map(|r| r.name.clone())
                .collect(),
        ),
    );
    q(
        "count_three_completed",
        "How many people successfully completed three poses? List them.".into(),
        count(
            records
                .iter()
                .filter(|r| r.completed().len() >= 3)
                .map(|r| r.name.clone())
                .collect(),
        ),
    );
    q(
        "count_none_completed",
        "How many people failed every pose they tried? List them.".into(),
        count(
            tried
                .iter()
                .filter(|r| r.completed().is_empty())
                .map(|r| r.name.clone())
                .collect(),
        ),
    );
    q(
        "count_no_sport",
        "How many people do not practise any sport? List them.".into(),
        count(
            records
                .iter()
                .filter(|r| r.bio.sports.is_empty())
                .map(|r| r.name.clone())
                .collect(),
        ),
    );
    q(
        "count_several_sports",
        "How many people practise more than one sport? List them.".into(),
        count(
            records
                .iter()
                .filter(|r| r.bio.sports.len() > 1)
                .map(|r| r.name.clone())
                .collect(),
        ),
    );
    // Poses failed by several people.
    let mut failed_by: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for r in records {
        for p in r.failed() {
            failed_by.entry(p).or_default().push(r.name.clone());
        }
    }
    let mut fb: Vec<_> = failed_by
        .into_iter()
        .filter(|(_, w)| w.len() >= 2)
        .collect();
    fb.sort_by(|a, b| b.1.len().cmp(&a.1.len()).then(a.0.cmp(&b.0)));
    for (p, who) in fb.iter().take(4) {
        q(
            "count_failed_pose",
            format!(
                "How many people failed the {} pose? List them.",
                p.replace('_', " ")
            ),
            count(who.clone()),
        );
    }
    let mut jobs: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for r in records {
        jobs.entry(r.name.clone())
            .or_default()
            .insert(r.bio.job.clone());
    }
    for (j, who) in shared(&jobs).iter().take(3) {
        q(
            "count_job",
            format!("How many people work as {j}? List them."),
            count(who.clone()),
        );
    }
    // Co-occurrence: some pairs that overlap and some that do not.
    let mut rng = Rng::derive(seed, "population");
    let top: Vec<&(String, Vec<String>)> = shared_interests.iter().take(10).collect();
    let (mut yes, mut no) = (Vec::new(), Vec::new());
    for (a, i) in top.iter().enumerate() {
        for j in top.iter().skip(a + 1) {
            let both = i.1.iter().any(|p| j.1.contains(p));
            if both {
                yes.push((i.0.clone(), j.0.clone()))
            } else {
                no.push((i.0.clone(), j.0.clone()))
            }
        }
    }
    for (pairs, want) in [(&mut yes, 3usize), (&mut no, 3usize)] {
        for _ in 0..want.min(pairs.len()) {
            let (x, y) = pairs.remove(rng.range(0, pairs.len()));
            let overlap = interests.values().any(|s| s.contains(&x) && s.contains(&y));
            q(
                "co_interest",
                format!("Is anyone who is interested in {x} also interested in {y}?"),
                Truth::YesNo { yes: overlap },
            );
        }
    }
    for (s, who) in shared_sports.iter().take(2) {
        let (i, _) = &shared_interests[rng.range(0, shared_interests.len().min(6))];
        let yes = who.iter().any(|p| interests[p].contains(i));
        q(
            "co_sport_interest",
            format!("Does anyone who practises {s} also enjoy {i}?"),
            Truth::YesNo { yes },
        );
    }
    // Comparisons between two people who differ.
    let by_name: BTreeMap<&str, &Record> = records.iter().map(|r| (r.name.as_str(), r)).collect();
    let people: Vec<&str> = by_name.keys().copied().collect();
    let mut made = 0;
    for _ in 0..50 {
        if made == 3 || people.len() < 2 {
            break;
        }
        let a = people[rng.range(0, people.len())];
        let b = people[rng.range(0, people.len())];
        let (ca, cb) = (by_name[a].completed().len(), by_name[b].completed().len());
        if a == b || ca == cb {
            continue;
        }
        let winner = if ca > cb { a } else { b };
        q(
            "compare_completed",
            format!("Who completed more poses, {a} or {b}?"),
            Truth::List {
                items: vec![winner.to_string()],
                vocabulary: vec![a.to_string(), b.to_string()],
            },
        );
        made += 1;
    }
    // Per level: success rate, poses failed most, hardest pose.
    let all_poses: BTreeSet<String> = records
        .iter()
        .flat_map(|r| r.attempts.iter().map(|a| a.pose.clone()))
        .collect();
    let mut best_level: Option<(f64, u8)> = None;
    for l in 1..=3u8 {
        let at: Vec<_> = records
            .iter()
            .filter(|r| r.level == Some(l))
            .flat_map(|r| r.attempts.iter())
            .collect();
        if at.is_empty() {
            continue;
        }
        let rate = 100.0 * at.iter().filter(|a| a.success).count() as f64 / at.len() as f64;
        if best_level.is_none_or(|(r, _)| rate > r) {
            best_level = Some((rate, l));
        }
        q(
            "level_success_rate",
            format!("What percentage of the poses tried at level {l} were completed?"),
            Truth::Number {
                value: rate,
                tolerance: 5.0,
            },
        );
        let mut per: BTreeMap<String, (usize, usize)> = BTreeMap::new();
        for a in &at {
            let e = per.entry(a.pose.clone()).or_default();
            e.0 += 1;
            e.1 += (!a.success) as usize;
        }
        let most = per.values().map(|v| v.1).max().unwrap_or(0);
        let question = if l == 1 {
            "Which poses do beginners (level 1) fail most?".to_string()
        } else {
            format!("Which poses are failed most at level {l}?")
        };
        if most > 0 {
            q(
                "level_most_failed",
                question,
                list(
                    per.iter()
                        .filter(|(_, v)| v.1 == most)
                        .map(|(p, _)| p.clone()),
                    &all_poses,
                ),
            );
        }
        let worst = per
            .values()
            .map(|v| v.1 as f64 / v.0 as f64)
            .fold(0.0, f64::max);
        if worst > 0.0 {
            q(
                "level_hardest",
                format!(
                    "What is the hardest pose at level {l}, the one with the lowest success rate?"
                ),
                list(
                    per.iter()
                        .filter(|(_, v)| (v.1 as f64 / v.0 as f64 - worst).abs() < 1e-9)
                        .map(|(p, _)| p.clone()),
                    &all_poses,
                ),
            );
        }
    }
    if let Some((_, l)) = best_level {
        q(
            "best_level",
            "Which training level has the highest pose success rate?".into(),
            Truth::Number {
                value: l as f64,
                tolerance: 0.0,
            },
        );
    }
    // Best performer: most poses completed at the highest level, then fastest.
    let score = |r: &Record| {
        let done = r.completed().len();
        let t: f64 = r
            .attempts
            .iter()
            .filter_map(|a| a.time_to_success_s)
            .sum::<f64>()
            / done.max(1) as f64;
        (r.level.unwrap_or(0) as usize * 10 + done, -t)
    };
    if let Some(best) = records
        .iter()
        .filter(|r| !r.completed().is_empty())
        .max_by(|a, b| {
            score(a)
                .partial_cmp(&score(b))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    {
        q(
            "best_performer",
            "Who is the best performer: the most poses completed at the highest level?".into(),
            list([best.name.clone()], &names),
        );
    }
    let mut sport_count: Vec<(String, usize)> = shared_sports
        .iter()
        .map(|(s, w)| (s.clone(), w.len()))
        .collect();
    if let Some(max) = sport_count.iter().map(|x| x.1).max() {
        sport_count.retain(|x| x.1 == max);
        let vocab: BTreeSet<String> = sports.values().flatten().cloned().collect();
        q(
            "most_common_sport",
            "What is the most common sport?".into(),
            list(sport_count.into_iter().map(|x| x.0), &vocab),
        );
    }
    out
}

//! `tutor bench memory`: long-term memory on a generated population of
//! users (10,000 by default): identity subgraph retrieval, a two-hop Cypher
//! aggregation, a RAG query over every summary, and the non-LLM part of
//! ingesting one more session into the persisted store. Figures, not
//! assertions; each is the median (and p95) of repeated runs in this process.

use anyhow::Result;
use serde_json::json;
use std::collections::BTreeMap;
use std::time::Instant;
use tutor_engine::memory::embed::Embedder;
use tutor_engine::memory::graph::cypher::{query, QueryOpts};
use tutor_engine::memory::graph::ingest::{plan, Fact};
use tutor_engine::memory::graph::model::Props;
use tutor_engine::memory::graph::render;
use tutor_engine::memory::graph::resolve::Resolver;
use tutor_engine::memory::graph::schema::Schema;
use tutor_engine::memory::graph::sources::{PoseAttempt, SessionDoc};
use tutor_engine::memory::graph::store::GraphStore;
use tutor_engine::memory::rag::{chunk, Chunk, RagIndex, CHUNK_CHARS, OVERLAP_CHARS};
use tutor_engine::session::Percentiles;
use tutor_engine::testing::FakeEmbedder;
use tutor_engine::trainer::PoseLibrary;

const SPORTS: [&str; 20] = [
    "swimming",
    "running",
    "cycling",
    "football",
    "tennis",
    "volleyball",
    "basketball",
    "climbing",
    "rowing",
    "skiing",
    "boxing",
    "golf",
    "hiking",
    "dancing",
    "surfing",
    "judo",
    "karate",
    "badminton",
    "handball",
    "rugby",
];
const HOBBIES: [&str; 24] = [
    "painting",
    "pottery",
    "reading",
    "chess",
    "cooking",
    "gardening",
    "photography",
    "knitting",
    "baking",
    "writing",
    "singing",
    "guitar",
    "piano",
    "drawing",
    "fishing",
    "birdwatching",
    "sewing",
    "woodwork",
    "origami",
    "puzzles",
    "gaming",
    "calligraphy",
    "crochet",
    "magic",
];
const INTERESTS: [&str; 16] = [
    "music",
    "travel",
    "history",
    "science",
    "art",
    "films",
    "nature",
    "technology",
    "politics",
    "food",
    "fashion",
    "languages",
    "astronomy",
    "animals",
    "theatre",
    "poetry",
];
const JOBS: [&str; 16] = [
    "nurse",
    "teacher",
    "engineer",
    "architect",
    "student",
    "chef",
    "lawyer",
    "doctor",
    "artist",
    "driver",
    "farmer",
    "writer",
    "designer",
    "pilot",
    "baker",
    "clerk",
];

/// A small deterministic generator (SplitMix64): the same seed, the same population.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    fn pick<'a>(&mut self, v: &[&'a str]) -> &'a str {
        v[(self.next() % v.len() as u64) as usize]
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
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

/// One generated session of user `u`, with its facts.
fn session(rng: &mut Rng, poses: &PoseLibrary, u: usize, s: usize) -> (SessionDoc, Vec<Fact>) {
    let user = format!("User{u:05}");
    let level = 1 + (rng.next() % 3) as u8;
    let sport = rng.pick(&SPORTS);
    let sport2 = rng.pick(&SPORTS);
    let hobby = rng.pick(&HOBBIES);
    let hobby2 = rng.pick(&HOBBIES);
    let interest = rng.pick(&INTERESTS);
    let job = rng.pick(&JOBS);
    let freq = ["weekly", "twice a week", "daily"][(rng.next() % 3) as usize];
    let mut attempts = Vec::new();
    for p in poses.level(level) {
        let mut errs = BTreeMap::new();
        for j in ["neck", "left_knee", "right_knee", "left_elbow"] {
            errs.insert(j.to_string(), (rng.unit() * 40.0 * 10.0).round() / 10.0);
        }
        let success = rng.unit() < 0.6;
        attempts.push(PoseAttempt {
            pose: p.name.clone(),
            success,
            mean_errors: errs,
            time_to_success_s: success.then(|| (rng.unit() * 40.0).round()),
            time_held_s: Some(if success {
                10.0
            } else {
                (rng.unit() * 9.0).round()
            }),
            frames: Some(300 + rng.next() % 600),
        });
    }
    let summary = format!(
        "# General information\nName: {user}\nSession: 2026{:02}{:02}-{s:06}-{u:07}\nLanguage: en\nTraining level: {level}\n\n\
         # Interests and activities\nHobbies: {hobby} and {hobby2}\nCurrent sports: {sport} {freq}, {sport2}\nPast sports: none\n\
         Yoga experience: some\n\n# Training\nDifficulties: balance\nFeedback: liked the {interest} talk\nOther: works as a {job}\n",
        1 + s % 12,
        1 + (u % 28)
    );
    let mut pf = Props::new();
    pf.insert("frequency".into(), json!(freq));
    pf.insert("current".into(), json!(true));
    let facts = vec![
        fact("PRACTISES", "Sport", sport, pf.clone()),
        fact("PRACTISES", "Sport", sport2, pf),
        fact("ENJOYS", "Hobby", hobby, Props::new()),
        fact("ENJOYS", "Hobby", hobby2, Props::new()),
        fact("INTERESTED_IN", "Interest", interest, Props::new()),
        fact("WORKS_AS", "Job", job, Props::new()),
        fact("FINDS_HARD", "Difficulty", "balance", Props::new()),
    ];
    let doc = SessionDoc {
        user: user.clone(),
        session: format!("2026{:02}{:02}-{s:06}-{u:07}", 1 + s % 12, 1 + (u % 28)),
        language: Some("en".into()),
        level: Some(level),
        summary,
        attempts,
        source: "generated".into(),
        digest: format!("{u}-{s}"),
        paper: None,
    };
    (doc, facts)
}

pub(super) fn timed<T>(n: usize, mut f: impl FnMut(usize) -> T) -> Percentiles {
    let mut v = Vec::with_capacity(n);
    for i in 0..n {
        let t = Instant::now();
        std::hint::black_box(f(i));
        v.push(t.elapsed().as_secs_f64() * 1000.0);
    }
    Percentiles::of(&v)
}

pub fn run(
    users: usize,
    seed: u64,
    custom_query: Option<&str>,
    minilm: Option<Box<dyn Embedder>>,
    server: Option<tutor_engine::memory::graph::backend::GraphTarget>,
) -> Result<()> {
    let poses = PoseLibrary::embedded();
    let resolver = Resolver::new(&poses);
    let schema = Schema::embedded();
    let mut rng = Rng(seed);
    eprintln!("generating {users} users with two sessions each ...");
    let t = Instant::now();
    let mut store = GraphStore::in_memory();
    let mut docs = Vec::new();
    for u in 0..users {
        for s in 0..2 {
            let (doc, facts) = session(&mut rng, &poses, u, s);
            let cs = plan(store.graph(), schema, &resolver, &doc, &facts);
            store.apply(&cs)?;
            if s == 1 {
                docs.push(doc);
            }
        }
    }
    let build_s = t.elapsed().as_secs_f64();
    let tmp = std::env::temp_dir().join(format!("tutor-bench-memory-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let t = Instant::now();
    store.save_to(&tmp.join("graph.kg"))?;
    let snapshot_s = t.elapsed().as_secs_f64();
    let g = store.graph();
    eprintln!("graph: {} nodes, {} relationships, built in {build_s:.1} s, snapshot written in {snapshot_s:.2} s", g.nodes.len(), g.rels.len());

    let identity = timed(1000, |i| {
        let name = format!("user{:05}", (i * 7919) % users);
        let p = store.graph().person(&name).expect("generated user");
        render::subgraph(store.graph(), p, 4)
    });
    let two_hop_q = "MATCH (l:TrainingLevel)<-[:HAS_LEVEL]-(p:Person)-[r:PERFORMED]->(y:YogaPose) WHERE r.success = false \
                     RETURN l.level AS level, y.name AS pose, count(*) AS failures ORDER BY failures DESC LIMIT 3";
    let two_hop_q = custom_query.unwrap_or(two_hop_q);
    let opts = QueryOpts::default();
    // The first query after a change builds the property columns it reads.
    let t = Instant::now();
    let rows = query(store.graph(), two_hop_q, &opts)?;
    let cold_ms = t.elapsed().as_secs_f64() * 1000.0;
    let two_hop = timed(20, |_| {
        query(store.graph(), two_hop_q, &opts).expect("runs")
    });
    let count_q =
        "MATCH (p:Person)-[:PRACTISES]->(s:Sport {name: 'swimming'}) RETURN count(DISTINCT p) AS n";
    let count = timed(20, |_| query(store.graph(), count_q, &opts).expect("runs"));

    eprintln!("building the RAG index over {} summaries ...", docs.len());
    let mut fake = FakeEmbedder { dim: 384 };
    let mut rag = RagIndex::in_memory(&fake)?;
    let mut chunks = Vec::new();
    let mut vectors = Vec::new();
    for d in &docs {
        for text in chunk::split(&d.summary, CHUNK_CHARS, OVERLAP_CHARS) {
            vectors.extend(fake.embed(std::slice::from_ref(&text))?.remove(0));
            chunks.push(Chunk {
                id: chunks.len() as u64,
                user: d.user.clone(),
                session: d.session.clone(),
                digest: d.digest.clone(),
                text,
            });
        }
    }
    let n_chunks = chunks.len();
    rag.bulk_load(chunks, vectors)?;
    let questions = [
        "who practises swimming twice a week",
        "people who enjoy pottery and painting",
        "nurses who find balance hard",
        "interested in astronomy",
    ];
    let qvecs: Vec<Vec<f32>> = questions
        .iter()
        .map(|q| fake.embed(&[q.to_string()]).expect("fake").remove(0))
        .collect();
    let rag_q = timed(200, |i| {
        rag.search(questions[i % 4], &qvecs[i % 4], None, 4)
            .expect("search")
    });
    let embed_q = minilm.map(|mut m| {
        let _ = m.embed(&["warm up".to_string()]);
        timed(20, |i| {
            m.embed(&[questions[i % 4].to_string()]).expect("embeds")
        })
    });

    // One more session for existing users, into the persisted store: plan,
    // indradb writes, the view kept up in place, one fsynced journal record.
    let mut persisted = GraphStore::open(&tmp.join("graph.kg"))?;
    let mut new = Vec::new();
    for i in 0..50 {
        new.push(session(&mut rng, &poses, (i * 131) % users, 2 + i));
    }
    // The first appends flush the snapshot just written from the page cache;
    // they are the benchmark's set-up, not an ingest.
    for w in 0..5 {
        let (doc, facts) = session(&mut rng, &poses, (w * 977) % users, 100 + w);
        let cs = plan(persisted.graph(), schema, &resolver, &doc, &facts);
        persisted.apply(&cs)?;
    }
    let ingest = timed(new.len(), |i| {
        let (doc, facts) = &new[i];
        let cs = plan(persisted.graph(), schema, &resolver, doc, facts);
        persisted.apply(&cs).expect("applies")
    });
    let beside = match &server {
        Some(target) => {
            let w = super::memory_server::Workload {
                users,
                store: &store,
                persisted: &tmp.join("graph.kg"),
                two_hop: two_hop_q,
                count: count_q,
                sessions: &new,
                resolver: &resolver,
            };
            Some(super::memory_server::compare(&w, target))
        }
        None => None,
    };
    let _ = std::fs::remove_dir_all(&tmp);
    let beside = beside.transpose()?;
    let report = json!({
        "users": users, "nodes": store.graph().nodes.len(), "relationships": store.graph().rels.len(), "rag_chunks": n_chunks,
        "build_s": build_s, "snapshot_s": snapshot_s,
        "identity_subgraph_ms": identity, "two_hop_aggregation_ms": two_hop, "two_hop_cold_ms": cold_ms, "two_hop_query": two_hop_q, "count_query_ms": count,
        "rag_query_ms": rag_q, "minilm_query_embedding_ms": embed_q,
        "ingest_one_session_ms": ingest, "two_hop_rows": rows.objects(),
        "falkordb": beside,
    });
    eprintln!(
        "identity subgraph retrieval   median {:.3} ms  p95 {:.3} ms  (target <= 5)",
        identity.median, identity.p95
    );
    eprintln!("two-hop Cypher aggregation    median {:.1} ms  p95 {:.1} ms  (target <= 50; first run after a change {cold_ms:.0} ms)", two_hop.median, two_hop.p95);
    eprintln!(
        "one-hop count query           median {:.1} ms  p95 {:.1} ms",
        count.median, count.p95
    );
    eprintln!("RAG query ({n_chunks} chunks)     median {:.2} ms  p95 {:.2} ms  (target <= 10; BM25 + dense + fusion, query vector given)", rag_q.median, rag_q.p95);
    if let Some(e) = &embed_q {
        eprintln!(
            "MiniLM query embedding        median {:.1} ms  p95 {:.1} ms",
            e.median, e.p95
        );
    }
    eprintln!("ingest one session (no LLM)   median {:.2} ms  p95 {:.2} ms  (target <= 50; plan + write + fsynced journal record)", ingest.median, ingest.p95);
    println!("{report}");
    Ok(())
}

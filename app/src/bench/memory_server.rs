//! `tutor bench memory --graph falkordb://…`: the same generated population
//! on a FalkorDB server beside the embedded store, in the same run, with the
//! same operations: identity recall as a session makes it (the store opened,
//! the person's subgraph rendered), the two-hop aggregation and the count
//! query (natively on the server), one session's ingest (no LLM), and
//! graph-query QA by code end to end (question → plan → query → answer).

use anyhow::{bail, Result};
use serde_json::{json, Value};
use std::path::Path;
use tutor_engine::memory::graph::backend::{GraphBackend, GraphTarget};
use tutor_engine::memory::graph::cypher::QueryOpts;
use tutor_engine::memory::graph::falkor::FalkorStore;
use tutor_engine::memory::graph::ingest::{plan, Fact};
use tutor_engine::memory::graph::recall::GraphRecall;
use tutor_engine::memory::graph::resolve::Resolver;
use tutor_engine::memory::graph::schema::Schema;
use tutor_engine::memory::graph::sources::SessionDoc;
use tutor_engine::memory::graph::store::{ChangeSet, GraphStore};
use tutor_engine::memory::planner::{self, Understood};
use tutor_engine::memory::recall::MemoryRecall;
use tutor_engine::session::Percentiles;

use super::memory::timed;

pub struct Workload<'a> {
    pub users: usize,
    pub store: &'a GraphStore,
    pub persisted: &'a Path,
    pub two_hop: &'a str,
    pub count: &'a str,
    pub sessions: &'a [(SessionDoc, Vec<Fact>)],
    pub resolver: &'a Resolver,
}

fn questions(users: usize) -> Vec<String> {
    let u = |i: usize| format!("user{:05}", (i * 7919) % users);
    vec![
        "Who practises swimming?".into(),
        format!("What sports does {} practise?", u(3)),
        format!("What hobbies does {} enjoy?", u(11)),
        "How many people find balance hard?".into(),
    ]
}

/// Question → plan → query → answer, as `tutor ask --method graph-query`
/// answers a question the planner understands.
fn answer(b: &dyn GraphBackend, resolver: &Resolver, q: &str) -> String {
    match planner::plan(b.graph(), resolver, q, None) {
        Some(Understood::Planned(p)) => match b.query(&p.cypher, &QueryOpts::default()) {
            Ok(r) => planner::render(&p.render, &r.objects()),
            Err(e) => format!("query failed: {e}"),
        },
        Some(Understood::Unknown(n)) => format!("unknown {n}"),
        None => "not understood".into(),
    }
}

fn ratio(server: &Percentiles, local: &Percentiles) -> f64 {
    if local.median > 0.0 {
        server.median / local.median
    } else {
        f64::NAN
    }
}

pub fn compare(w: &Workload, target: &GraphTarget) -> Result<Value> {
    let GraphTarget::Falkor { host, port, graph } = target else {
        bail!("not a server: {target}");
    };
    let mut server = FalkorStore::connect(host, *port, graph)?;
    let held = server.graph().nodes.len();
    if held > 0 {
        bail!("{target} holds {held} nodes; the benchmark writes {} generated people into the graph it is given and deletes it after, so give it an empty graph (another name after the last /)", w.users);
    }
    eprintln!("loading the same graph into {target} ...");
    let t = std::time::Instant::now();
    let all = w.store.as_change_set()?;
    for part in all.nodes.chunks(5_000) {
        server.apply(&ChangeSet {
            nodes: part.to_vec(),
            ..Default::default()
        })?;
    }
    for part in all.edges.chunks(2_000) {
        server.apply(&ChangeSet {
            edges: part.to_vec(),
            ..Default::default()
        })?;
    }
    let load_s = t.elapsed().as_secs_f64();
    let result = measure(w, target, &mut server, load_s);
    // The generated people leave with the benchmark, whatever happened.
    server.delete_graphs()?;
    result
}

fn measure(
    w: &Workload,
    target: &GraphTarget,
    server: &mut FalkorStore,
    load_s: f64,
) -> Result<Value> {
    let local_target = GraphTarget::Embedded(w.persisted.to_path_buf());
    let name = |i: usize| format!("user{:05}", (i * 7919) % w.users);
    let recall = |t: &GraphTarget| {
        let r = GraphRecall::new(t.clone());
        timed(5, |i| r.recall(&name(i)).expect("recalls").expect("known"))
    };
    eprintln!("identity recall (store opened, subgraph rendered) ...");
    let recall_local = recall(&local_target);
    let recall_server = recall(target);
    let opts = QueryOpts::default();
    let local: &dyn GraphBackend = w.store;
    let q = |b: &dyn GraphBackend, src: &str| timed(20, |_| b.query(src, &opts).expect("runs"));
    // Warm both once (the embedded executor builds its columns on first use).
    let _ = local.query(w.two_hop, &opts)?;
    let _ = server.query(w.two_hop, &opts)?;
    let two_local = q(local, w.two_hop);
    let two_server = q(server, w.two_hop);
    // As sets: rows tied on the ORDER BY may come in either order.
    let sorted = |mut r: Vec<Vec<Value>>| {
        r.sort_by_key(|x| serde_json::to_string(x).unwrap_or_default());
        r
    };
    let same_two =
        sorted(local.query(w.two_hop, &opts)?.rows) == sorted(server.query(w.two_hop, &opts)?.rows);
    let count_local = q(local, w.count);
    let count_server = q(server, w.count);
    let qs = questions(w.users);
    let mut same_answers = 0;
    for question in &qs {
        let (a, b) = (
            answer(local, w.resolver, question),
            answer(server, w.resolver, question),
        );
        if a == b {
            same_answers += 1;
        } else {
            eprintln!("answers differ for {question:?}: embedded {a:?}, server {b:?}");
        }
    }
    let qa_local = timed(8, |i| answer(local, w.resolver, &qs[i % qs.len()]));
    let qa_server = timed(8, |i| answer(server, w.resolver, &qs[i % qs.len()]));
    let schema = Schema::embedded();
    let ingest_server = timed(w.sessions.len(), |i| {
        let (doc, facts) = &w.sessions[i];
        let cs = plan(server.graph(), schema, w.resolver, doc, facts);
        server.apply(&cs).expect("applies")
    });
    let rows = [
        (
            "identity recall (open + subgraph)",
            &recall_local,
            &recall_server,
        ),
        ("two-hop aggregation", &two_local, &two_server),
        ("one-hop count query", &count_local, &count_server),
        ("graph-query QA by code", &qa_local, &qa_server),
    ];
    eprintln!(
        "\n{:<36} {:>22} {:>22} {:>7}",
        "on the same graph", "embedded median/p95", "FalkorDB median/p95", "ratio"
    );
    for (what, l, s) in rows {
        eprintln!(
            "{what:<36} {:>10.2} / {:>8.2} ms {:>10.2} / {:>8.2} ms {:>6.1}x",
            l.median,
            l.p95,
            s.median,
            s.p95,
            ratio(s, l)
        );
    }
    eprintln!(
        "{:<36} {:>22} {:>10.2} / {:>8.2} ms",
        "ingest one session (no LLM)", "(above)", ingest_server.median, ingest_server.p95
    );
    eprintln!(
        "loaded in {load_s:.1} s; two-hop rows equal: {same_two}; answers equal: {same_answers}/{}",
        qs.len()
    );
    Ok(json!({
        "target": target.to_string(), "load_s": load_s,
        "identity_recall_ms": {"embedded": recall_local, "falkordb": recall_server},
        "two_hop_aggregation_ms": {"embedded": two_local, "falkordb": two_server},
        "count_query_ms": {"embedded": count_local, "falkordb": count_server},
        "graph_query_qa_ms": {"embedded": qa_local, "falkordb": qa_server},
        "ingest_one_session_ms": {"falkordb": ingest_server},
        "two_hop_rows_equal": same_two, "answers_equal": same_answers, "questions": qs,
    }))
}

//! Hardening: arithmetic, `range()` and nesting give errors, never panics,
//! wrapped values or a blown stack.

use super::bounds::{MAX_EXPR_DEPTH, MAX_QUERY_BYTES};
use super::funcs::MAX_RANGE_LEN;
use super::{query, CypherError, QueryOpts};
use crate::memory::graph::model::Graph;
use serde_json::{json, Value};

fn run(src: &str) -> Result<Vec<Value>, CypherError> {
    let g = Graph::build(Vec::new(), Vec::new());
    query(&g, src, &QueryOpts::default()).map(|r| r.rows.into_iter().flatten().collect())
}

fn err(src: &str) -> String {
    match run(src) {
        Ok(v) => panic!("{src} gave {v:?}, not an error"),
        Err(e) => e.to_string(),
    }
}

/// Runs `f` on a thread with the default 2 MiB stack of spawned threads,
/// whatever RUST_MIN_STACK says.
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(2 * 1024 * 1024)
        .spawn(f)
        .expect("a thread")
        .join()
        .expect("no panic and no overflow")
}

#[test]
fn integer_overflow_is_an_error_not_a_panic_or_a_wrapped_value() {
    for src in [
        "RETURN (-9223372036854775807-1)/-1",
        "RETURN (-9223372036854775807-1) % -1",
        "RETURN 9223372036854775807 + 1",
        "RETURN -9223372036854775807 - 2",
        "RETURN 4611686018427387904 * 2",
        "RETURN -(-9223372036854775807-1)",
        "RETURN abs(-9223372036854775807-1)",
        "UNWIND [9223372036854775807, 1] AS x RETURN sum(x)",
    ] {
        let e = err(src);
        assert!(e.contains("integer overflow in "), "{src}: {e}");
    }
    assert_eq!(
        run("RETURN 9223372036854775806 + 1").unwrap(),
        [json!(i64::MAX)]
    );
    assert_eq!(
        run("RETURN -7 / 2, -7 % 2").unwrap(),
        [json!(-3), json!(-1)]
    );
}

#[test]
fn integer_division_by_zero_is_an_error() {
    for src in ["RETURN 1 / 0", "RETURN 1 % 0"] {
        assert!(err(src).contains("division by zero"), "{src}");
    }
}

#[test]
fn range_neither_wraps_nor_runs_away() {
    let top = run("RETURN range(9223372036854775805, 9223372036854775807)").unwrap();
    assert_eq!(
        top,
        [json!([i64::MAX - 2, i64::MAX - 1, i64::MAX])],
        "stops at the end instead of wrapping"
    );
    let bottom = run("RETURN range(-9223372036854775807 + 1, -9223372036854775807 - 1, -1)");
    assert_eq!(
        bottom.unwrap(),
        [json!([i64::MIN + 2, i64::MIN + 1, i64::MIN])]
    );
    let wide =
        run("RETURN range(-9223372036854775807 - 1, 9223372036854775807, 9223372036854775807)");
    assert_eq!(wide.unwrap(), [json!([i64::MIN, -1, i64::MAX - 1])]);
    assert!(err("RETURN range(1, 5, 0)").contains("step must not be 0"));
    let e = err("RETURN range(0, 9223372036854775807)");
    assert!(
        e.contains(&format!("at most {MAX_RANGE_LEN}")),
        "names the cap: {e}"
    );
    let e = err("RETURN range(-9223372036854775807 - 1, 9223372036854775807)");
    assert!(e.contains("elements"), "{e}");
    assert_eq!(
        run(&format!("RETURN size(range(1, {MAX_RANGE_LEN}))")).unwrap(),
        [json!(MAX_RANGE_LEN as i64)]
    );
    assert_eq!(run("RETURN range(5, 1)").unwrap(), [json!([])]);
    assert_eq!(run("RETURN range(5, 1, -2)").unwrap(), [json!([5, 3, 1])]);
}

#[test]
fn deep_queries_are_refused_before_anything_recurses() {
    // Each under MAX_QUERY_BYTES, so the depth check is what refuses them.
    let deep = [
        format!("RETURN 1{}", "+1".repeat(20_000)),
        format!("RETURN {}1{}", "(".repeat(20_000), ")".repeat(20_000)),
        format!("RETURN {}1{}", "[".repeat(20_000), "]".repeat(20_000)),
        format!("RETURN {}true", "NOT ".repeat(10_000)),
        format!("RETURN {}1", "- ".repeat(20_000)),
        format!("WITH {{a: 1}} AS m RETURN m{}", ".a".repeat(20_000)),
        format!("WITH 1 AS order RETURN order{}", "+order".repeat(5_000)),
        format!(
            "RETURN {}1{}",
            "CASE WHEN true THEN ".repeat(2_000),
            " END".repeat(2_000)
        ),
    ];
    assert!(deep.iter().all(|q| q.len() <= MAX_QUERY_BYTES));
    // The issue's own query: 20,000 spaced `+ 1` is also over the length cap.
    let spaced = format!("RETURN 1{}", " + 1".repeat(20_000));
    let (errors, spaced) = on_small_stack(move || {
        (
            deep.iter().map(|q| run(q)).collect::<Vec<_>>(),
            run(&spaced),
        )
    });
    for e in errors {
        match e {
            Err(CypherError::TooDeep { line: 1, max, .. }) => assert_eq!(max, MAX_EXPR_DEPTH),
            other => panic!("not refused as too deep: {other:?}"),
        }
    }
    assert!(
        matches!(
            spaced,
            Err(CypherError::TooLong { .. } | CypherError::TooDeep { .. })
        ),
        "{spaced:?}"
    );
    let e = err(&format!("RETURN 1{}", "+1".repeat(20_000)));
    assert!(
        e.contains(&format!("more than {MAX_EXPR_DEPTH} levels deep at 1:")),
        "{e}"
    );
}

#[test]
fn queries_at_the_depth_limit_run_on_a_small_stack() {
    let n = MAX_EXPR_DEPTH;
    let at_limit = [
        format!("RETURN 1{}", " + 1".repeat(n)),
        format!("RETURN {}1{}", "(".repeat(n - 1), ")".repeat(n - 1)),
        format!("RETURN {}1{}", "[".repeat(n - 1), "]".repeat(n - 1)),
        format!("RETURN {}true", "NOT ".repeat(n)),
    ];
    let results = on_small_stack(move || at_limit.iter().map(|q| run(q)).collect::<Vec<_>>());
    for r in results {
        assert!(r.is_ok(), "{r:?}");
    }
    assert_eq!(
        run(&format!("RETURN 1{}", " + 1".repeat(n))).unwrap(),
        [json!(n as i64 + 1)]
    );
    // Strings and comments are not nesting.
    let quoted = format!(
        "RETURN '{}' /* {} */",
        "(+".repeat(10_000),
        "[-".repeat(10_000)
    );
    assert!(run(&quoted).is_ok());
}

#[test]
fn over_long_queries_are_refused_by_length() {
    let src = format!("RETURN '{}'", "x".repeat(MAX_QUERY_BYTES));
    match run(&src) {
        Err(CypherError::TooLong { bytes, max }) => {
            assert_eq!((bytes, max), (src.len(), MAX_QUERY_BYTES))
        }
        other => panic!("{other:?}"),
    }
}

//! `tutor bench robot`: rpc round trips to a real `yarp rpcserver --echo` on
//! loopback, with a plain TCP echo in the same process as the floor.

use anyhow::{anyhow, Context, Result};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tutor_engine::robot::{Action, Backoff, Expression, RobotDriver, RobotReport, Supervised};
use tutor_engine::session::Percentiles;
use tutor_yarp::{bottle, Carrier, Connection, Dialect, NameServer};

fn ms(v: &[f64]) -> String {
    let p = Percentiles::of(v);
    format!("median {:.3} ms, p95 {:.3} ms", p.median, p.p95)
}

struct Kill(Vec<Child>);
impl Drop for Kill {
    fn drop(&mut self) {
        for c in &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Re-runs itself inside `unshare -n` (YARP tries multicast; it must stay on
/// loopback), then starts yarpserver and an echo port from `yarp_bin`.
pub fn run(yarp_bin: &Path, n: usize) -> Result<()> {
    if std::env::var_os("TUTOR_BENCH_NETNS").is_none() {
        let exe = std::env::current_exe()?;
        let status = Command::new("unshare")
            .args([
                "-n",
                "--",
                "sh",
                "-c",
                "ip link set lo up && exec \"$0\" \"$@\"",
            ])
            .arg(exe)
            .args(std::env::args_os().skip(1))
            .env("TUTOR_BENCH_NETNS", "1")
            .status()
            .context("unshare -n (needs root or user namespaces)")?;
        return if status.success() {
            Ok(())
        } else {
            Err(anyhow!("the benchmark failed inside the network namespace"))
        };
    }
    let conf = std::env::temp_dir().join(format!("tutor-bench-yarp-{}", std::process::id()));
    std::fs::create_dir_all(&conf)?;
    let bin = |b: &str| -> Result<PathBuf> {
        let p = yarp_bin.join(b);
        p.exists()
            .then_some(p.clone())
            .ok_or_else(|| anyhow!("{} is missing: run ./setup-yarp.sh", p.display()))
    };
    Command::new(bin("yarp")?)
        .args(["conf", "127.0.0.1", "10000"])
        .env("YARP_CONFIG_HOME", &conf)
        .output()?;
    let spawn = |b: &str, args: &[&str]| -> Result<Child> {
        Ok(Command::new(bin(b)?)
            .args(args)
            .env("YARP_CONFIG_HOME", &conf)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()?)
    };
    let mut peers = Kill(vec![spawn(
        "yarpserver",
        &["--ip", "127.0.0.1", "--socket", "10000"],
    )?]);
    let ns = NameServer::new("127.0.0.1:10000");
    let wait = |what: &str, f: &dyn Fn() -> bool| -> Result<()> {
        let t0 = Instant::now();
        while !f() {
            if t0.elapsed() > Duration::from_secs(10) {
                return Err(anyhow!("{what} did not come up"));
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        Ok(())
    };
    wait("yarpserver", &|| ns.list().is_ok())?;
    let port = "/icub/face/emotions/in";
    peers.0.push(spawn("yarp", &["rpcserver", "--echo", port])?);
    wait(port, &|| {
        ns.query(port)
            .ok()
            .and_then(|r| r.addr().ok())
            .is_some_and(|a| std::net::TcpStream::connect(a).is_ok())
    })?;
    let addr = ns.query(port)?.addr()?;
    let cmd = bottle::from_text("set all hap")?;
    println!("YARP rpc round trip on loopback to `yarp rpcserver --echo`, {n} calls each:");
    for (name, carrier) in [
        ("text carrier", Carrier::Text),
        ("tcp carrier", Carrier::Tcp(Dialect::Yarp3)),
    ] {
        let mut c = Connection::open(addr, port, "/bench/out", carrier, Duration::from_secs(2))?;
        let mut t = Vec::with_capacity(n);
        for _ in 0..n {
            let t0 = Instant::now();
            c.rpc(&cmd)?;
            t.push(t0.elapsed().as_secs_f64() * 1000.0);
        }
        c.close();
        println!("  {name:<28} {}", ms(&t));
    }
    // The whole driver: queue, the robot thread, the rpc, the report.
    let cfg = tutor_models::robot::yarp::YarpConfig {
        nameserver: "127.0.0.1:10000".into(),
        ..Default::default()
    };
    let tr = tutor_models::robot::yarp::YarpTransport::new(cfg).map_err(|e| anyhow!("{e}"))?;
    let mut d = Supervised::start("yarp", tr.describe(), tr, Backoff::default());
    let mut t = Vec::with_capacity(n);
    for i in 0..n + 1 {
        let t0 = Instant::now();
        d.act(Action::Expression {
            expression: Expression::Happy,
        });
        let r = d.flush(Duration::from_secs(2));
        if !r.iter().any(|r| matches!(r, RobotReport::Done { .. })) {
            return Err(anyhow!("the driver did not act: {r:?}"));
        }
        if i > 0 {
            t.push(t0.elapsed().as_secs_f64() * 1000.0);
        }
    }
    println!("  {:<28} {}", "driver act + report (text)", ms(&t));
    // The floor: a bare TCP line echo in this process.
    let l = std::net::TcpListener::bind("127.0.0.1:0")?;
    let a = l.local_addr()?;
    std::thread::spawn(move || {
        if let Ok((s, _)) = l.accept() {
            let mut w = s.try_clone().unwrap();
            for line in BufReader::new(s).lines().map_while(Result::ok) {
                let _ = w.write_all(format!("{line}\n").as_bytes());
            }
        }
    });
    let s = std::net::TcpStream::connect(a)?;
    s.set_nodelay(true)?;
    let mut w = s.try_clone()?;
    let mut r = BufReader::new(s);
    let mut t = Vec::with_capacity(n);
    let mut line = String::new();
    for _ in 0..n {
        let t0 = Instant::now();
        w.write_all(b"set all hap\n")?;
        line.clear();
        r.read_line(&mut line)?;
        t.push(t0.elapsed().as_secs_f64() * 1000.0);
    }
    println!("  {:<28} {}", "reference: bare TCP echo", ms(&t));
    let _ = std::fs::remove_dir_all(&conf);
    Ok(())
}

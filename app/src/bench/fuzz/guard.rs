//! What ends a run from outside the parser: a watchdog for inputs that
//! run too long, and a SIGABRT handler for the ones that abort (a stack
//! overflow or a failed allocation cannot be caught as a panic). Both save
//! the running input first, so that every failure leaves its reproducer.

use super::HANG;
use std::hash::{Hash, Hasher};
use std::path::PathBuf;
use std::sync::atomic::{AtomicPtr, AtomicU64, AtomicUsize, Ordering::SeqCst};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

/// What the watchdog and the abort handler need to save the input that is
/// running: a buffer that is never reallocated during a target's run.
pub struct Live {
    /// Milliseconds since [`epoch`] when the running input started, + 1;
    /// 0 between inputs.
    pub started: AtomicU64,
    pub ptr: AtomicPtr<u8>,
    pub len: AtomicUsize,
    /// The artifacts folder of the target running, and its name.
    pub target: Mutex<Option<(String, PathBuf)>>,
    /// The file the abort handler writes, as a C string.
    pub abort_path: AtomicPtr<libc::c_char>,
}

pub static LIVE: Live = Live {
    started: AtomicU64::new(0),
    ptr: AtomicPtr::new(std::ptr::null_mut()),
    len: AtomicUsize::new(0),
    target: Mutex::new(None),
    abort_path: AtomicPtr::new(std::ptr::null_mut()),
};

pub fn epoch() -> Instant {
    static E: OnceLock<Instant> = OnceLock::new();
    *E.get_or_init(Instant::now)
}

/// A file name from the input's hash: the same crash found twice is one
/// file.
pub fn artifact_name(kind: &str, input: &[u8]) -> String {
    let mut h = std::hash::DefaultHasher::new();
    input.hash(&mut h);
    format!("{kind}-{:016x}", h.finish())
}

/// Every 200 ms: an input running past [`HANG`] is saved and the process
/// ends (the parser cannot be interrupted from outside).
pub fn watchdog() {
    static STARTED: std::sync::Once = std::sync::Once::new();
    STARTED.call_once(|| {
        std::thread::spawn(watch);
    });
}

fn watch() {
    loop {
        std::thread::sleep(Duration::from_millis(200));
        let started = LIVE.started.load(SeqCst);
        if started == 0
            || epoch().elapsed().as_millis() as u64 + 1 - started < HANG.as_millis() as u64
        {
            continue;
        }
        let (ptr, len) = (LIVE.ptr.load(SeqCst), LIVE.len.load(SeqCst));
        if ptr.is_null() {
            continue;
        }
        // SAFETY: the buffer lives (and is never reallocated) for the whole
        // target's run, and the input in it is only read while it runs.
        let input = unsafe { std::slice::from_raw_parts(ptr, len) }.to_vec();
        if LIVE.started.load(SeqCst) != started {
            continue;
        }
        let (name, dir) = LIVE.target.lock().unwrap().clone().unwrap_or_default();
        let path = dir.join(artifact_name("hang", &input));
        let saved = std::fs::write(&path, &input).map(|()| path.display().to_string());
        eprintln!(
            "fuzz: {name}: one input ran past {} s; input: {}",
            HANG.as_secs(),
            saved.unwrap_or_else(|e| format!("not saved ({e})"))
        );
        std::process::exit(3);
    }
}

/// On SIGABRT (a stack overflow or a failed allocation ends in abort) the
/// running input is written to the target's `abort-<pid>` file, with only
/// async-signal-safe calls; then the abort goes on.
extern "C" fn on_abort(_sig: libc::c_int) {
    let path = LIVE.abort_path.load(SeqCst);
    let (ptr, len) = (LIVE.ptr.load(SeqCst), LIVE.len.load(SeqCst));
    if path.is_null() || ptr.is_null() || LIVE.started.load(SeqCst) == 0 {
        return;
    }
    // SAFETY: open/write/close/strlen are async-signal-safe; the path and
    // the buffer outlive the target's run.
    unsafe {
        let fd = libc::open(path, libc::O_WRONLY | libc::O_CREAT | libc::O_TRUNC, 0o644);
        if fd >= 0 {
            libc::write(fd, ptr.cast(), len);
            libc::close(fd);
        }
        let msg = b"fuzz: aborted on an input (a stack overflow or an allocation failure); input: ";
        libc::write(2, msg.as_ptr().cast(), msg.len());
        libc::write(2, path.cast(), libc::strlen(path));
        libc::write(2, b"\n".as_ptr().cast(), 1);
    }
}

pub fn catch_aborts() {
    // SAFETY: a plain sigaction with a handler that only makes
    // async-signal-safe calls; it resets itself, so the abort still ends
    // the process.
    unsafe {
        let mut sa: libc::sigaction = std::mem::zeroed();
        sa.sa_sigaction = on_abort as extern "C" fn(libc::c_int) as libc::sighandler_t;
        sa.sa_flags = libc::SA_RESETHAND | libc::SA_ONSTACK;
        libc::sigemptyset(&mut sa.sa_mask);
        libc::sigaction(libc::SIGABRT, &sa, std::ptr::null_mut());
    }
}

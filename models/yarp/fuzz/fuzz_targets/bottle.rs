//! Bytes from the network into both Bottle parsers: no panic, no huge
//! allocation, and whatever parses re-encodes to something that parses the same.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tutor_yarp::bottle::{from_binary, from_text, to_binary, to_text, BinaryReader, Dialect};

fuzz_target!(|data: &[u8]| {
    for d in [Dialect::Yarp3, Dialect::Yarp4] {
        if let Ok(b) = from_binary(data, d) {
            // Compared as bytes: a NaN never equals itself as a value.
            let again = to_binary(&b, d);
            let back = from_binary(&again, d).expect("our own bytes parse");
            assert_eq!(to_binary(&back, d), again);
        }
        // The streaming reader, as an rpc reply arrives.
        let mut r = BinaryReader::new(data, d, 1 << 20);
        let _ = r.read_bottle();
    }
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(b) = from_text(text) {
            let line = to_text(&b);
            let back = from_text(&line).expect("our own text parses");
            // NaN never equals itself; compare the text instead.
            assert_eq!(to_text(&back), line);
        }
    }
});

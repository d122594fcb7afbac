//! Fuzzes the scene-file parser: any input is parsed into a scene (stretch
//! or wound) or a typed error whose message can be formatted — never a
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use monolayer::scene_file::{parse, parse_scene};

fuzz_target!(|data: &[u8]| {
    // the parser takes text; arbitrary bytes are read lossily (invalid
    // UTF-8 becomes U+FFFD, which the TOML lexer must handle too)
    let text = String::from_utf8_lossy(data);
    match parse(&text, "fuzz.toml") {
        Ok(scene) => {
            let _ = format!("{scene:?}");
        }
        Err(e) => {
            let _ = (e.to_string(), e.key(), e.line());
        }
    }
    // the stretch-only entry point, which refuses wound scenes by name
    if let Err(e) = parse_scene(&text, "fuzz.toml") {
        let _ = e.to_string();
    }
});

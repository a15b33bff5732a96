//! `include/faultmon_client.h` declares exactly the library's C functions, and its
//! `faultmon_domain` has the Rust struct's fields in the Rust order (a C caller that fills a
//! field the library reads under another name would open the wrong domain).

use std::collections::BTreeSet;

const LIB: &str = include_str!("../src/lib.rs");
const HEADER: &str = include_str!("../include/faultmon_client.h");

fn rust_functions() -> BTreeSet<String> {
    LIB.lines()
        .filter_map(|l| l.trim().split_once("extern \"C\" fn "))
        .map(|(_, rest)| rest.split('(').next().unwrap_or("").to_string())
        .collect()
}

fn header_functions() -> BTreeSet<String> {
    HEADER
        .lines()
        .filter(|l| !l.trim_start().starts_with('*') && !l.trim_start().starts_with("/*"))
        .filter_map(|l| {
            let name = l.split('(').next()?.rsplit([' ', '*']).next()?;
            (l.contains('(') && name.starts_with("faultmon_")).then(|| name.to_string())
        })
        .collect()
}

/// The field names between `open` and the closing brace, in order.
fn fields(text: &str, open: &str, sep: char) -> Vec<String> {
    let body = text.split_once(open).expect(open).1;
    let body = body.split_once('}').expect("closing brace").0;
    body.lines()
        .map(|l| l.trim())
        .filter(|l| !l.starts_with("//") && !l.starts_with("/*") && l.contains(sep))
        .filter_map(|l| {
            let decl = l.split(sep).next()?;
            let name = decl.rsplit([' ', '*']).next()?.trim();
            (!name.is_empty()).then(|| name.to_string())
        })
        .collect()
}

#[test]
fn the_header_declares_every_function_of_the_library_and_no_other() {
    let rust = rust_functions();
    assert!(rust.len() >= 6, "{rust:?}");
    assert_eq!(rust, header_functions());
}

#[test]
fn the_domain_struct_has_the_same_fields_in_the_same_order() {
    let rust: Vec<String> = fields(LIB, "pub struct FaultmonDomain {", ':')
        .into_iter()
        .map(|f| f.trim_start_matches("pub ").to_string())
        .collect();
    let c = fields(HEADER, "typedef struct faultmon_domain {", ';');
    assert_eq!(rust.len(), 5, "{rust:?}");
    assert_eq!(rust, c);
}

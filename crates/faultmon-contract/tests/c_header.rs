//! The C header compiles, and every struct it declares is the Rust contract's, field by field:
//! the same fields in the same order, at the same offsets, of the same sizes
//! (`faultmon_contract::layout` is the one source).

use faultmon_contract::layout::{layouts, Layout};
use std::path::Path;
use std::process::Command;

/// The header's structs as declared: `(name without faultmon_, field names in order)`.
fn header_structs(text: &str) -> Vec<(String, Vec<String>)> {
    // Comments out first (they span lines, and some name fields in prose).
    let mut code = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("/*") {
        code.push_str(&rest[..i]);
        rest = rest[i..].find("*/").map_or("", |j| &rest[i + j + 2..]);
    }
    code.push_str(rest);
    let mut out = Vec::new();
    let mut rest = code.as_str();
    while let Some(i) = rest.find("typedef struct faultmon_") {
        let after = &rest[i + "typedef struct faultmon_".len()..];
        let name: String = after
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let open = after.find('{').expect("struct body");
        let close = after.find('}').expect("struct end");
        let body = &after[open + 1..close];
        let mut fields = Vec::new();
        for decl in body.split(';') {
            let decl = decl
                .lines()
                .filter(|l| !l.trim_start().starts_with("FAULTMON_TYPE_NAME"))
                .collect::<Vec<_>>()
                .join(" ");
            let decl = decl.trim();
            if decl.is_empty() {
                continue;
            }
            // `type a, b[N], c`: the type is the first word.
            let (_ty, names) = decl.split_once(char::is_whitespace).expect("a declaration");
            for n in names.split(',') {
                let n = n.trim();
                let n = n.split('[').next().unwrap_or(n).trim();
                fields.push(n.to_string());
            }
        }
        out.push((name, fields));
        rest = &after[close..];
    }
    out
}

fn c_compiler() -> Option<&'static str> {
    let cc = ["cc", "gcc", "clang"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok());
    if cc.is_none() {
        assert!(
            std::env::var("FAULTMON_REQUIRE_ALL").as_deref() != Ok("1"),
            "FAULTMON_REQUIRE_ALL=1 but there is no C compiler to check include/faultmon.h"
        );
        eprintln!("SKIPPED: no C compiler to check include/faultmon.h");
    }
    cc
}

/// Every struct of the header, field by field, against `faultmon_contract::layout`.
#[test]
fn c_header_matches_the_rust_layout_field_by_field() {
    let include = Path::new(env!("CARGO_MANIFEST_DIR")).join("include");
    let header = std::fs::read_to_string(include.join("faultmon.h")).unwrap();
    let declared = header_structs(&header);
    let rust = layouts();
    let names = |v: &[(String, Vec<String>)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(
        names(&declared),
        rust.iter().map(|l| l.name.to_string()).collect::<Vec<_>>(),
        "the header declares other structs than the contract (or in another order)"
    );
    for ((name, fields), l) in declared.iter().zip(&rust) {
        let rust_fields: Vec<&str> = l.fields.iter().map(|f| f.name).collect();
        assert_eq!(
            fields.iter().map(String::as_str).collect::<Vec<_>>(),
            rust_fields,
            "faultmon_{name}: the header's fields are not the contract's"
        );
    }
    let Some(cc) = c_compiler() else {
        return;
    };
    // A program that prints every struct's size and every field's offset and size.
    let mut prog = String::from(
        "#include <stddef.h>\n#include <stdio.h>\n#include \"faultmon.h\"\nint main(void){\n",
    );
    for Layout { name, fields, .. } in &rust {
        prog.push_str(&format!(
            "printf(\"{name} %zu\\n\", sizeof(faultmon_{name}));\n"
        ));
        for f in fields {
            prog.push_str(&format!(
                "printf(\"{name}.{0} %zu %zu\\n\", offsetof(faultmon_{name}, {0}), sizeof(((faultmon_{name}*)0)->{0}));\n",
                f.name
            ));
        }
    }
    prog.push_str("return 0;}\n");
    let dir = std::env::temp_dir().join(format!("faultmon-h-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("t.c");
    std::fs::write(&src, prog).unwrap();
    let exe = dir.join("t");
    let out = Command::new(cc)
        .args(["-std=c11", "-Wall", "-Werror", "-I"])
        .arg(&include)
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Command::new(&exe).output().unwrap();
    let got = String::from_utf8_lossy(&run.stdout).to_string();
    let mut want = String::new();
    for l in &rust {
        want.push_str(&format!("{} {}\n", l.name, l.size));
        for f in &l.fields {
            want.push_str(&format!("{}.{} {} {}\n", l.name, f.name, f.offset, f.size));
        }
    }
    for (g, w) in got.lines().zip(want.lines()) {
        assert_eq!(g, w, "C (left) and Rust (right) disagree");
    }
    assert_eq!(got.lines().count(), want.lines().count());
    std::fs::remove_dir_all(&dir).ok();
}

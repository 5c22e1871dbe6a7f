//! docs/runtime.md shows this crate's code: every block marked `<!-- source: PATH -->` is the
//! whole file at PATH, every block marked `<!-- excerpt: PATH -->` a verbatim part of it, so
//! the code on the page is the code the README's test command builds and flies.

use std::path::Path;

#[test]
fn the_code_in_runtime_md_is_this_crates_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let doc = std::fs::read_to_string(root.join("docs/runtime.md")).unwrap();
    let mut checked = Vec::new();
    let mut rest = doc.as_str();
    while let Some(at) = rest.find("<!-- ") {
        rest = &rest[at + 5..];
        let Some((marker, after)) = rest.split_once(" -->\n") else {
            continue;
        };
        let Some((kind, path)) = marker.split_once(": ") else {
            continue;
        };
        if kind != "source" && kind != "excerpt" {
            continue;
        }
        let body = after
            .strip_prefix("```rust\n")
            .unwrap_or_else(|| panic!("`<!-- {marker} -->` is not followed by a ```rust block"));
        let end = body
            .find("\n```\n")
            .unwrap_or_else(|| panic!("the block of `{marker}` does not end"));
        let block = &body[..end + 1];
        let file = std::fs::read_to_string(root.join(path))
            .unwrap_or_else(|e| panic!("{path}, named in docs/runtime.md: {e}"));
        if kind == "source" {
            assert!(
                block == file,
                "docs/runtime.md's copy of {path} differs from the file"
            );
        } else {
            assert!(
                file.contains(block),
                "docs/runtime.md's excerpt of {path} is not in the file"
            );
        }
        checked.push(format!("{kind} {path}"));
        rest = &body[end..];
    }
    assert_eq!(
        checked,
        [
            "source examples/vendor_fence/src/lib.rs",
            "excerpt examples/vendor_fence/src/fly.rs"
        ]
    );
}

//! Graph loading, params and `--set` overrides (design.md §3.1): where a bad param is, what
//! an override reaches, and its errors. The test registry and helpers are in `common/`.

mod common;

use common::*;

#[test]
fn bad_params_point_inside_the_params() {
    // Unknown field `sepc` at offset 49; ron reports just after the name, we point at its start.
    let lamp = r#"(id: "lamp", type: "lamp", params: (spec: "D65", sepc: 1))"#;
    let d = one(&graph(&[lamp]), &[]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("bad-param", Some("lamp"), 3, 58)
    );
    assert!(d.message.contains("`sepc` in `Lamp`"), "{}", d.message);
    // A wrong type in a nested field on the params' second line: line 2, col 24 is `"x"`.
    // Line 1 of the params slice starts mid-line, line 2 starts at the file's column 1.
    let text = "(nodes: [(id: \"lamp\", type: \"lamp\", params: (spec: \"D65\",\n    lens: Some((focal: \"x\"))))])";
    let d = one(text, &[]);
    assert_eq!((d.code, d.line, d.col), ("bad-param", 2, 24));
    // check() errors have no position: the whole params value, offset 35.
    let lamp = r#"(id: "lamp", type: "lamp", params: (spec: "bogus"))"#;
    let d = one(&graph(&[lamp]), &[]);
    assert_eq!((d.code, d.line, d.col), ("bad-param", 3, 44));
    assert!(
        d.message.contains("unknown illuminant `bogus`"),
        "{}",
        d.message
    );
}

#[test]
fn override_reaches_a_nested_field_inside_an_option() {
    let lamp = r#"(id: "lamp", type: "lamp", params: (spec: "D65", lens: Some((focal: 50, name: "kit"))))"#;
    let g = ok(&graph(&[lamp]), &[set("lamp.lens.focal=35.5")]);
    let want = Lamp {
        spec: "D65".into(),
        lens: Some(Lens {
            focal: 35.5,
            name: "kit".into(),
        }),
        interp: Interp::Linear,
    };
    assert_eq!(node(&g, "lamp").instance.canonical_params(), to_ron(&want));
}

#[test]
fn override_creates_params_when_absent() {
    let g = ok(
        &graph(&[r#"(id: "src", type: "source")"#]),
        &[set("src.count=7"), set("src.label=\"a b\"")],
    );
    let want = Source {
        count: 7,
        label: "a b".into(),
    };
    assert_eq!(node(&g, "src").instance.canonical_params(), to_ron(&want));
}

#[test]
fn override_bare_identifier_is_taken_as_a_string_when_needed() {
    // `--set lamp.spec="A"` arrives as `A`; `Cubic` is a real enum variant and must stay one.
    let g = ok(
        &graph(&[LAMP]),
        &[set("lamp.spec=A"), set("lamp.interp=Cubic")],
    );
    let want = Lamp {
        spec: "A".into(),
        lens: None,
        interp: Interp::Cubic,
    };
    assert_eq!(node(&g, "lamp").instance.canonical_params(), to_ron(&want));
    // Text that is not RON at all is a string too.
    let g = ok(&graph(&[LAMP]), &[set("lamp.spec=my lamp 2")]);
    let want = Lamp {
        spec: "my lamp 2".into(),
        ..Lamp::default()
    };
    assert_eq!(node(&g, "lamp").instance.canonical_params(), to_ron(&want));
}

#[test]
fn override_errors() {
    // Unknown node: no place in the file, nearest id suggested.
    let d = one(&graph(&[SRC, LAMP]), &[set("lampp.spec=A")]);
    assert_eq!(
        (d.code, d.node, d.line, d.col),
        ("bad-override", None, 0, 0)
    );
    assert_eq!(d.help.as_deref(), Some("did you mean `lamp`?"));
    // A bare identifier where an integer belongs fails as a string too: the original error,
    // at the params value (offset 36), saying which --set caused it.
    let d = one(&graph(&[SRC]), &[set("src.count=abc")]);
    assert_eq!(
        (d.code, d.node.as_deref(), d.line, d.col),
        ("bad-param", Some("src"), 3, 45)
    );
    assert!(d.message.contains("Expected integer"), "{}", d.message);
    assert!(
        d.message.contains("(after --set src.count=abc)"),
        "{}",
        d.message
    );
    // A path through a non-struct.
    let d = one(&graph(&[SRC]), &[set("src.count.x=1")]);
    assert_eq!((d.code, d.line, d.col), ("bad-override", 3, 45));
    assert!(d.message.contains("`count` is a number"), "{}", d.message);
    // The lamp refuses `bogus` both as an identifier (ron: a string is expected) and as a
    // string (its check): the original error is reported, the string's in the help.
    let d = one(&graph(&[LAMP]), &[set("lamp.spec=bogus")]);
    assert!(d.message.contains("Expected string"), "{}", d.message);
    assert!(
        d.help
            .as_deref()
            .is_some_and(|h| h.contains("unknown illuminant `bogus`")),
        "{:?}",
        d.help
    );
}

#[test]
fn a_misspelt_param_gets_a_did_you_mean_and_ron_messages_are_spaced() {
    let d = one(
        &graph(&[r#"(id: "lamp", type: "lamp", params: (spek: "D65"))"#]),
        &[],
    );
    assert_eq!(d.code, "bad-param");
    assert_eq!(d.help.as_deref(), Some("did you mean `spec`?"));
    // ron 0.8 writes "named `spek`in `Lamp`"; every word is separated.
    assert!(d.message.contains("`spek` in `Lamp`"), "{}", d.message);
    let d = one(
        &graph(&[r#"(id: "lamp", type: "lamp", params: (interp: Cubik))"#]),
        &[],
    );
    assert_eq!(d.help.as_deref(), Some("did you mean `Cubic`?"));
    assert!(!d.message.contains("`in"), "{}", d.message);
}

//! The parser and printer on valid and hostile input.

use std::ops::Range;

use super::*;

fn parsed(text: &str) -> RonNode {
    match parse(text) {
        Ok(n) => n,
        Err(e) => panic!("`{text}` should parse: {e}"),
    }
}

fn slice<'a>(text: &'a str, span: &Range<usize>) -> &'a str {
    text.get(span.clone()).unwrap_or("<bad span>")
}

#[test]
fn spans_cover_exactly_the_source_of_each_value() {
    // Expected spans are read off the text by hand.
    let text = r#"Cam( a : 1 , b: "x\"y", c: [1, 2,], d: {"k": Some(3)}, e: None )"#;
    let n = parsed(text);
    assert_eq!(n.span, 0..text.len());
    let fields = n.fields().unwrap_or_default();
    let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["a", "b", "c", "d", "e"]);
    let a = &fields[0];
    assert_eq!(slice(text, &a.name_span), "a");
    assert_eq!(slice(text, &a.value.span), "1");
    assert_eq!(slice(text, &fields[1].value.span), r#""x\"y""#);
    assert_eq!(fields[1].value.as_str(), Some("x\"y"));
    assert_eq!(slice(text, &fields[2].value.span), "[1, 2,]");
    assert_eq!(slice(text, &fields[3].value.span), r#"{"k": Some(3)}"#);
    assert_eq!(slice(text, &fields[4].value.span), "None");
    assert_eq!(fields[4].value.value, RonValue::Ident("None".into()));
    match &fields[3].value.value {
        RonValue::Map(entries) => {
            assert_eq!(slice(text, &entries[0].value.span), "Some(3)");
        }
        other => panic!("expected a map, got {other:?}"),
    }
}

#[test]
fn scalars_decode_as_rust_would() {
    // Escapes as defined by RON 0.8 (`parse_escape` in ron's parse.rs).
    assert_eq!(
        parsed(r#""a\n\t\\\"\'\0\x41\u{e9}\u{1F600}""#).as_str(),
        Some("a\n\t\\\"'\0A\u{e9}\u{1F600}")
    );
    assert_eq!(
        parsed(r##"r#"no "escapes" \n"#"##).as_str(),
        Some(r#"no "escapes" \n"#)
    );
    assert_eq!(parsed(r#"r"plain""#).as_str(), Some("plain"));
    assert_eq!(parsed("'x'").value, RonValue::Char('x'));
    assert_eq!(parsed(r"'\''").value, RonValue::Char('\''));
    assert_eq!(parsed("true").value, RonValue::Bool(true));
    assert_eq!(parsed("()").value, RonValue::Unit);
    assert_eq!(parsed("r#a.b-c").value, RonValue::Ident("a.b-c".into()));
    let cases: [(&str, f64); 9] = [
        ("42", 42.0),
        ("-7", -7.0),
        ("+1_000", 1000.0),
        ("2.5", 2.5),
        ("-1.5e-3", -1.5e-3),
        ("6E2", 600.0),
        ("0xff", 255.0),
        ("0b101", 5.0),
        (".5", 0.5),
    ];
    for (text, want) in cases {
        let n = parsed(text);
        assert_eq!(n.value, RonValue::Number(text.into()), "{text}");
        assert_eq!(n.as_f64(), Some(want), "{text}");
    }
    assert_eq!(parsed("-inf").as_f64(), Some(f64::NEG_INFINITY));
}

#[test]
fn comments_and_trailing_commas_are_trivia() {
    let text = "// head\n( /* a /* nested */ comment */ a: [1,], // tail\n b: (1, 2,), )";
    let n = parsed(text);
    let b = n.field("b").map(|f| &f.value);
    assert_eq!(
        b.map(|b| slice(text, &b.span)),
        Some("(1, 2,)"),
        "tuple span"
    );
    assert!(
        matches!(b.map(|b| &b.value), Some(RonValue::Tuple { name: None, items }) if items.len() == 2)
    );
}

#[test]
fn syntax_errors_carry_the_offset_of_the_problem() {
    // Offsets counted by hand in each text.
    let cases: [(&str, usize); 9] = [
        ("(a: 1,, b: 2)", 6),
        ("(a: 1 b: 2)", 6),
        ("\"abc", 0),
        ("[1, 2", 5),
        ("(a 1)", 3),
        ("{\"k\" 1}", 5),
        ("/* open", 0),
        ("1 2", 2),
        ("'ab'", 2),
    ];
    for (text, offset) in cases {
        match parse(text) {
            Err(e) => assert_eq!(e.offset, offset, "`{text}`: {e}"),
            Ok(n) => panic!("`{text}` should not parse, got {n:?}"),
        }
    }
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let text = "[".repeat(100_000);
    let e = parse(&text).err().map(|e| e.offset);
    assert_eq!(e, Some(MAX_DEPTH + 1));
}

#[test]
fn printing_round_trips_through_ron_itself() {
    // Independent reference: the `ron` crate's own parser must read the printed text to
    // the same `ron::Value` as the original text.
    let texts = [
        r#"(a: 1, b: "q\"\n\u{1}", c: [1.5, -2e3, 0x10], d: {"k": Some((x: 'c'))}, e: None)"#,
        r##"Named(s: r#"raw "str""#, t: (1, true, ()), u: Variant(2, 3), v: [])"##,
        "/* c */ [ (a: 1,), {}, (), ]",
    ];
    for text in texts {
        let printed = print(&parsed(text));
        let want: Result<ron::Value, _> = ron::from_str(text);
        let got: Result<ron::Value, _> = ron::from_str(&printed);
        assert!(want.is_ok(), "ron rejects the original `{text}`");
        assert_eq!(got.ok(), want.ok(), "printed `{printed}` from `{text}`");
        // And our own parser reads the printed text to the same tree shape.
        assert_eq!(print(&parsed(&printed)), printed);
    }
}

#[test]
fn set_path_inserts_and_replaces_nested_fields() {
    let mut n = parsed("(a: 1, lens: Some((focal: 50)))");
    let v = |t: &str| parsed(t);
    assert_eq!(n.set_path(&["a".into()], v("2")), Ok(()));
    assert_eq!(
        n.set_path(&["lens".into(), "focal".into()], v("35")),
        Ok(())
    );
    assert_eq!(
        n.set_path(&["new".into(), "deep".into()], v("\"x\"")),
        Ok(())
    );
    assert_eq!(
        print(&n),
        r#"(a: 2, lens: Some((focal: 35)), new: (deep: "x"))"#
    );
    let mut unit = parsed("()");
    assert_eq!(unit.set_path(&["spec".into()], v("\"A\"")), Ok(()));
    assert_eq!(print(&unit), r#"(spec: "A")"#);
    assert_eq!(
        n.set_path(&["a".into(), "b".into()], v("1")),
        Err("`a` is a number, not a struct with fields".to_string())
    );
}

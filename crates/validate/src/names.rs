//! FMI 2.0 variable names (§2.2.9): the structured naming convention's
//! grammar, and the characters a flat name may not hold.

/// Why `name` breaks the structured convention, or None:
/// `name = identifier | "der(" identifier ["," unsignedInteger] ")"`.
pub fn structured_problem(name: &str) -> Option<String> {
    let chars: Vec<char> = name.chars().collect();
    let mut at = 0;
    let result = if name.starts_with("der(") {
        at = 4;
        identifier(&chars, &mut at).and_then(|()| {
            if chars.get(at) == Some(&',') {
                at += 1;
                unsigned(&chars, &mut at)?;
            }
            expect(&chars, &mut at, ')')
        })
    } else {
        identifier(&chars, &mut at)
    };
    match result {
        Err(why) => Some(why),
        Ok(()) if at < chars.len() => Some(format!("unexpected '{}' at character {}", chars[at], at + 1)),
        Ok(()) => None,
    }
}

/// Why a flat name is illegal: it may hold any characters but line breaks and tabs.
pub fn flat_problem(name: &str) -> Option<String> {
    [('\r', "carriage return"), ('\n', "line feed"), ('\t', "tab")]
        .iter()
        .find(|(c, _)| name.contains(*c))
        .map(|(_, what)| format!("it holds a {what} character"))
}

type Parsed = Result<(), String>;

fn expect(chars: &[char], at: &mut usize, wanted: char) -> Parsed {
    match chars.get(*at) {
        Some(&c) if c == wanted => {
            *at += 1;
            Ok(())
        }
        Some(&c) => Err(format!("expected '{wanted}' at character {}, found '{c}'", *at + 1)),
        None => Err(format!("expected '{wanted}' at the end")),
    }
}

/// `identifier = bname [arrayIndices] {"." bname [arrayIndices]}`
fn identifier(chars: &[char], at: &mut usize) -> Parsed {
    loop {
        bname(chars, at)?;
        if chars.get(*at) == Some(&'[') {
            *at += 1;
            unsigned(chars, at)?;
            while chars.get(*at) == Some(&',') {
                *at += 1;
                unsigned(chars, at)?;
            }
            expect(chars, at, ']')?;
        }
        if chars.get(*at) != Some(&'.') {
            return Ok(());
        }
        *at += 1;
    }
}

fn nondigit(c: char) -> bool {
    c == '_' || c.is_ascii_alphabetic()
}

/// `bname = nondigit {nondigit | digit} | qname`
fn bname(chars: &[char], at: &mut usize) -> Parsed {
    match chars.get(*at) {
        Some('\'') => qname(chars, at),
        Some(&c) if nondigit(c) => {
            while chars.get(*at).is_some_and(|&c| nondigit(c) || c.is_ascii_digit()) {
                *at += 1;
            }
            Ok(())
        }
        Some(&c) => Err(format!("a name part cannot start with '{c}' (character {})", *at + 1)),
        None => Err("a name part is missing at the end".to_string()),
    }
}

/// `qname = "'" (qchar | escape) {qchar | escape} "'"`
fn qname(chars: &[char], at: &mut usize) -> Parsed {
    const QCHARS: &str = "!#$%&()*+,-./:;<>=?@[]^{}|~ ";
    const ESCAPED: &str = "'\"?\\abfnrtv";
    let start = *at;
    *at += 1;
    let mut count = 0;
    loop {
        match chars.get(*at) {
            Some('\'') if count > 0 => {
                *at += 1;
                return Ok(());
            }
            Some('\\') if chars.get(*at + 1).is_some_and(|c| ESCAPED.contains(*c)) => *at += 2,
            Some(&c) if nondigit(c) || c.is_ascii_digit() || QCHARS.contains(c) => *at += 1,
            Some(&c) => return Err(format!("'{c}' is not allowed in a quoted name (character {})", *at + 1)),
            None => return Err(format!("the quoted name from character {} is not closed", start + 1)),
        }
        count += 1;
    }
}

fn unsigned(chars: &[char], at: &mut usize) -> Parsed {
    let start = *at;
    while chars.get(*at).is_some_and(char::is_ascii_digit) {
        *at += 1;
    }
    if *at == start {
        return Err(format!("expected a number at character {}", start + 1));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_structured_grammar_of_fmi_2() {
        for fine in ["x", "_a1.b_2", "a[1].b[2,3]", "der(x)", "der(a.b,2)", "'quoted name!'", "a.'b c'.d", r"'it\'s'"] {
            assert_eq!(structured_problem(fine), None, "{fine}");
        }
        for (bad, words) in [
            ("1x", "cannot start with '1'"),
            ("a..b", "cannot start with '.'"),
            ("a[]", "expected a number"),
            ("a[1", "expected ']'"),
            ("der(x", "expected ')'"),
            ("a b", "unexpected ' '"),
            ("''", "not allowed in a quoted name"),
            ("'open", "not closed"),
            ("a.", "missing at the end"),
            ("", "missing at the end"),
        ] {
            let problem = structured_problem(bad).unwrap_or_default();
            assert!(problem.contains(words), "{bad:?}: {problem}");
        }
    }

    #[test]
    fn flat_names_may_hold_anything_but_line_breaks_and_tabs() {
        assert_eq!(flat_problem("a b.c[1] (x)"), None);
        assert_eq!(flat_problem("a\tb").as_deref(), Some("it holds a tab character"));
        assert!(flat_problem("a\nb").unwrap().contains("line feed"));
    }
}

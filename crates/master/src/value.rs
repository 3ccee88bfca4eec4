//! Typed values: a parameter's text becomes a value of its variable's type
//! here, once, by the same rules whether it came from an SSD, a `.ssv` or
//! `--param`.

pub use fmi2_sys::Kind;

#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Real(x) => write!(f, "{x}"),
            Value::Integer(i) => write!(f, "{i}"),
            Value::Boolean(b) => write!(f, "{b}"),
            Value::String(s) => write!(f, "{s}"),
        }
    }
}

/// An xs:boolean: true, false, 1 or 0, around whitespace.
pub fn xml_boolean(text: &str) -> Option<bool> {
    match text.trim() {
        "true" | "1" => Some(true),
        "false" | "0" => Some(false),
        _ => None,
    }
}

impl Value {
    /// Parses `text` as a value of `kind` within [min, max]; the error says
    /// what is valid.
    pub fn parse(text: &str, kind: Kind, min: Option<f64>, max: Option<f64>) -> Result<Value, String> {
        let t = text.trim();
        let value = match kind {
            Kind::Real => match t.parse::<f64>() {
                Ok(x) if x.is_finite() => Value::Real(x),
                _ => return Err(format!("\"{text}\" is not a finite Real number")),
            },
            Kind::Integer => match t.parse::<i32>() {
                Ok(i) => Value::Integer(i),
                Err(_) => return Err(format!("\"{text}\" is not an Integer (a whole number such as 3 or -1)")),
            },
            Kind::Boolean => match xml_boolean(t) {
                Some(b) => Value::Boolean(b),
                None => return Err(format!("\"{text}\" is not a Boolean; the valid values are true, false, 1 and 0")),
            },
            Kind::String => Value::String(text.to_string()),
        };
        if let Some(x) = value.number() {
            if min.is_some_and(|m| x < m) || max.is_some_and(|m| x > m) {
                let bound = |b: Option<f64>| b.map_or("unbounded".to_string(), |b| b.to_string());
                return Err(format!("{x} lies outside [{}, {}]", bound(min), bound(max)));
            }
        }
        Ok(value)
    }

    /// Real and Integer values as numbers, for range checks.
    fn number(&self) -> Option<f64> {
        match self {
            Value::Real(x) => Some(*x),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texts_parse_by_type_and_range_and_say_what_is_valid() {
        assert_eq!(Value::parse(" 2.5 ", Kind::Real, None, None), Ok(Value::Real(2.5)));
        assert!(Value::parse("nan", Kind::Real, None, None).is_err());
        assert!(Value::parse("1e3", Kind::Integer, None, None).unwrap_err().contains("not an Integer"));
        assert!(Value::parse("maybe", Kind::Boolean, None, None).unwrap_err().contains("true, false"));
        assert_eq!(Value::parse("1", Kind::Boolean, None, None), Ok(Value::Boolean(true)));
        assert!(Value::parse("3", Kind::Integer, Some(0.0), Some(2.0)).unwrap_err().contains("outside [0, 2]"));
    }
}

//! Messages to the importer's fmi2CallbackLogger.

use std::ffi::{c_char, c_void, CString};

use fmi2_sys::{CallbackLogger, Status};

/// The LogCategories every FMU declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Events,
    Calls,
    Warning,
    Discard,
    Error,
    Fatal,
}

impl Category {
    pub const ALL: [Category; 6] =
        [Category::Events, Category::Calls, Category::Warning, Category::Discard, Category::Error, Category::Fatal];

    pub fn name(self) -> &'static str {
        match self {
            Category::Events => "logEvents",
            Category::Calls => "logCalls",
            Category::Warning => "logStatusWarning",
            Category::Discard => "logStatusDiscard",
            Category::Error => "logStatusError",
            Category::Fatal => "logStatusFatal",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Category::Events => "Initialization, parameter adoption and other model events (debug)",
            Category::Calls => "Every fmi2 function call (debug)",
            Category::Warning => "Messages with status fmi2Warning",
            Category::Discard => "Messages with status fmi2Discard",
            Category::Error => "Messages with status fmi2Error",
            Category::Fatal => "Messages with status fmi2Fatal",
        }
    }

    pub fn status(self) -> Status {
        match self {
            Category::Events | Category::Calls => Status::Ok,
            Category::Warning => Status::Warning,
            Category::Discard => Status::Discard,
            Category::Error => Status::Error,
            Category::Fatal => Status::Fatal,
        }
    }

    fn is_debug(self) -> bool {
        matches!(self, Category::Events | Category::Calls)
    }

    fn index(self) -> usize {
        self as usize
    }

    pub fn from_name(name: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// The importer's logger, with our own copy of the instance name.
pub struct Logger {
    callback: Option<CallbackLogger>,
    environment: *mut c_void,
    instance_name: CString,
    enabled: [bool; Category::ALL.len()],
    /// The last message sent, kept for tests and for error reports.
    pub last_message: String,
}

impl Logger {
    /// Status categories start enabled; debug categories follow `debug`.
    pub fn new(callback: Option<CallbackLogger>, environment: *mut c_void, instance_name: CString, debug: bool) -> Self {
        let mut enabled = [true; Category::ALL.len()];
        for c in Category::ALL {
            if c.is_debug() {
                enabled[c.index()] = debug;
            }
        }
        Logger { callback, environment, instance_name, enabled, last_message: String::new() }
    }

    pub fn instance_name(&self) -> &str {
        self.instance_name.to_str().unwrap_or("?")
    }

    pub fn is_enabled(&self, category: Category) -> bool {
        self.enabled[category.index()]
    }

    /// fmi2SetDebugLogging: an empty list means every category.
    pub fn set_enabled(&mut self, on: bool, categories: &[&str]) -> Result<(), String> {
        if categories.is_empty() {
            self.enabled = [on; Category::ALL.len()];
            return Ok(());
        }
        let mut parsed = Vec::with_capacity(categories.len());
        for name in categories {
            match Category::from_name(name) {
                Some(c) => parsed.push(c),
                None => {
                    let known: Vec<_> = Category::ALL.iter().map(|c| c.name()).collect();
                    return Err(format!("unknown log category \"{name}\"; the categories are {}", known.join(", ")));
                }
            }
        }
        for c in parsed {
            self.enabled[c.index()] = on;
        }
        Ok(())
    }

    pub fn log(&mut self, category: Category, message: &str) {
        self.last_message.clear();
        self.last_message.push_str(message);
        if !self.is_enabled(category) {
            return;
        }
        let Some(callback) = self.callback else { return };
        let text = CString::new(escape(message)).unwrap_or_default();
        let category_name = CString::new(category.name()).unwrap_or_default();
        // SAFETY: the importer promised a valid logger; every string is NUL
        // terminated and outlives the call. `%` is escaped, so the message
        // holds no conversion the variadic logger could act on.
        unsafe {
            callback(
                self.environment,
                self.instance_name.as_ptr(),
                category.status().raw(),
                category_name.as_ptr(),
                text.as_ptr() as *const c_char,
            );
        }
    }
}

/// The logger treats the message as a printf format, and FMI reads `#...#`
/// as a variable reference, so both `%` and `#` are doubled.
pub fn escape(message: &str) -> String {
    let mut out = String::with_capacity(message.len() + 8);
    for ch in message.chars() {
        match ch {
            '%' => out.push_str("%%"),
            '#' => out.push_str("##"),
            '\0' => out.push(' '),
            _ => out.push(ch),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_percent_and_hash() {
        assert_eq!(escape("100% of #1"), "100%% of ##1");
    }

    #[test]
    fn unknown_category_is_refused_by_name() {
        let mut logger = Logger::new(None, std::ptr::null_mut(), CString::new("x").unwrap(), false);
        let err = logger.set_enabled(true, &["logNonsense"]).unwrap_err();
        assert!(err.contains("logNonsense") && err.contains("logStatusError"));
        assert!(!logger.is_enabled(Category::Events));
        logger.set_enabled(true, &["logEvents"]).unwrap();
        assert!(logger.is_enabled(Category::Events));
        logger.set_enabled(false, &[]).unwrap();
        assert!(!logger.is_enabled(Category::Error));
    }
}

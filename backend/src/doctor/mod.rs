//! `comeback doctor`: what a team runs on the rover before a run. It lists
//! the serial ports and video devices the computer has, opens every device
//! the configuration names through the same drivers `comeback run` uses
//! and reports what answered, then checks the host: the data folder, the
//! clock, free disk, real-time permission and the bind address.
//!
//! Each finding is a [`Check`]; `needed` ones that fail make the exit code 1.
//! [`Report::table`] is the human form, [`Report::to_json`] the one JSON
//! object for scripts.

pub mod devices;
pub mod host;

use serde::Serialize;

/// How a check came out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Works as the configuration needs.
    Ok,
    /// Works, but something deserves a look (no GPS fix yet, no real-time
    /// permission, a console only this computer can reach).
    Warn,
    /// Missing or not answering.
    Fail,
    /// A listing, nothing to judge.
    Info,
}

impl Status {
    fn label(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Warn => "warn",
            Status::Fail => "FAIL",
            Status::Info => "info",
        }
    }
}

/// One finding.
#[derive(Debug, Clone, Serialize)]
pub struct Check {
    /// `drive`, `gps`, ... for configured devices; `data_dir`, `clock`,
    /// `disk`, `realtime`, `bind`, `serial_ports`, `video_devices`.
    pub name: String,
    pub status: Status,
    /// What was found, for a person.
    pub detail: String,
    /// Whether the configuration needs it: a needed check that fails
    /// makes the exit code 1.
    pub needed: bool,
    /// Figures a script may want (counts, fix quality, frame size, ...),
    /// beside the other fields in the JSON.
    #[serde(flatten)]
    pub data: serde_json::Map<String, serde_json::Value>,
}

impl Check {
    pub fn new(name: &str, status: Status, needed: bool, detail: impl Into<String>) -> Self {
        Self {
            name: name.to_string(),
            status,
            detail: detail.into(),
            needed,
            data: serde_json::Map::new(),
        }
    }

    pub fn with(mut self, key: &str, value: impl Serialize) -> Self {
        if let Ok(v) = serde_json::to_value(value) {
            self.data.insert(key.to_string(), v);
        }
        self
    }
}

/// Everything doctor found.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub config: String,
    pub checks: Vec<Check>,
}

impl Report {
    /// The names of the needed checks that failed.
    pub fn missing(&self) -> Vec<&str> {
        self.checks
            .iter()
            .filter(|c| c.needed && c.status == Status::Fail)
            .map(|c| c.name.as_str())
            .collect()
    }

    pub fn ok(&self) -> bool {
        self.missing().is_empty()
    }

    /// One JSON object: `ok`, `missing`, `config`, `checks`.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "ok": self.ok(),
            "missing": self.missing(),
            "config": self.config,
            "checks": self.checks,
        })
    }

    /// A fixed-width table, one line per check (a long detail wraps onto
    /// lines of its own, indented).
    pub fn table(&self) -> String {
        let width = self
            .checks
            .iter()
            .map(|c| c.name.len())
            .max()
            .unwrap_or(5)
            .max(5);
        let mut out = format!("{:width$}  STATUS  DETAIL\n", "CHECK");
        for c in &self.checks {
            let mut lines = c.detail.lines();
            out.push_str(&format!(
                "{:width$}  {:6}  {}\n",
                c.name,
                c.status.label(),
                lines.next().unwrap_or("")
            ));
            for l in lines {
                out.push_str(&format!("{:width$}          {l}\n", ""));
            }
        }
        let missing = self.missing();
        if missing.is_empty() {
            out.push_str("\nready: everything the configuration needs answered\n");
        } else {
            out.push_str(&format!(
                "\nNOT READY: missing or silent: {}\n",
                missing.join(", ")
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_needed_check_is_named_and_an_unneeded_one_is_not() {
        let r = Report {
            config: "c.toml".into(),
            checks: vec![
                Check::new("gps", Status::Ok, true, "12 sentences"),
                Check::new("beacon", Status::Fail, true, "no answer\nsecond line"),
                Check::new("realtime", Status::Fail, false, "no CAP_SYS_NICE"),
            ],
        };
        assert_eq!(r.missing(), vec!["beacon"]);
        let j = r.to_json();
        assert_eq!(j["ok"], false);
        assert_eq!(j["missing"][0], "beacon");
        let with = Check::new("gps", Status::Ok, true, "").with("fix_quality", 1);
        assert_eq!(serde_json::to_value(&with).unwrap()["fix_quality"], 1);
        let t = r.table();
        assert!(t.contains("beacon    FAIL    no answer"), "{t}");
        assert!(t.contains("NOT READY: missing or silent: beacon"), "{t}");
        assert!(t.contains("\n                  second line\n"), "{t}");
    }
}

//! What an import saw: counts and the reasons for every skipped item.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// An item that was not imported, and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Skip {
    /// The file.
    pub file: String,
    /// The element, e.g. `dynamicObstacle 31`.
    pub element: String,
    /// A short reason from a fixed vocabulary (used as the counting key), e.g. `parked`.
    pub reason: String,
    /// Details for people.
    pub detail: String,
}

/// Counts over one or many imported files.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ImportReport {
    /// Files read.
    pub files: usize,
    /// Samples produced.
    pub scenes: usize,
    /// Distinct egos (recorded objects that produced at least one sample).
    pub egos: usize,
    /// Approach lanes whose connector starts the stop-line table moved (`crate::stop_lines`); left out
    /// of the JSON when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub stop_lines_moved: usize,
    /// Skips by reason.
    pub skipped: BTreeMap<String, usize>,
    /// Every skip.
    pub skips: Vec<Skip>,
}

impl ImportReport {
    /// Records a skip.
    pub fn skip(&mut self, file: &str, element: String, reason: &str, detail: String) {
        *self.skipped.entry(reason.to_string()).or_insert(0) += 1;
        self.skips.push(Skip {
            file: file.to_string(),
            element,
            reason: reason.to_string(),
            detail,
        });
    }

    /// Adds another report's counts to this one.
    pub fn merge(&mut self, other: ImportReport) {
        self.files += other.files;
        self.scenes += other.scenes;
        self.egos += other.egos;
        self.stop_lines_moved += other.stop_lines_moved;
        for (reason, n) in other.skipped {
            *self.skipped.entry(reason).or_insert(0) += n;
        }
        self.skips.extend(other.skips);
    }
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

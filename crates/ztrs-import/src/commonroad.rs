//! Placeholder, replaced by the CommonRoad importer.

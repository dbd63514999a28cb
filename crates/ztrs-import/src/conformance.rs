//! Placeholder, replaced by the conformance importer.

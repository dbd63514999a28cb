//! Bird's-eye-view debug pictures (placeholder).

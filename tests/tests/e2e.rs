//! End-to-end tests over data-fixtures/.

//! Batch entry points (placeholder while the tree moves).

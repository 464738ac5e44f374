//! The default optimiser, driven by the exact change of the physical error.

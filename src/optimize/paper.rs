//! The paper's stochastic algorithm (§4.1–4.2, Algorithm 1).

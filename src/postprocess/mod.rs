//! Post-processing for fabrication (§4.3): indecisive cells, one connected piece per layer.

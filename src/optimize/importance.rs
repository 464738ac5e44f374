//! Pixel importance for the bottom-up phase (§4.2): patch errors, user masks, edges, gateways.

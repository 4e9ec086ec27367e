//! Emitters that need more than the contract: Graphviz, the static SVG timeline, the viewer page.
pub mod dot;
pub mod svg;
pub mod view;

//! Files: tables written with their provenance, tables read back, Markdown.

pub mod data;
pub mod markdown;
pub mod tables;
pub mod track;

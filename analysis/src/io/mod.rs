//! Files: tables written with their provenance, tables read back, Markdown, the benchmark
//! history.

pub mod bench_history;
pub mod data;
pub mod markdown;
pub mod tables;
pub mod track;

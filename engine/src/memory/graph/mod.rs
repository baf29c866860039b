//! Long-term memory: the knowledge graph (embedded indradb, or a FalkorDB
//! server behind the same [`backend::GraphBackend`]), its schema, ingest from
//! memory datasets, openCypher queries, renderers and exports.

pub mod backend;
pub mod cypher;
pub mod export;
pub mod extract;
pub mod falkor;
pub mod forget;
pub mod ingest;
pub mod lexicon;
pub mod model;
pub mod prose;
pub mod recall;
pub mod render;
pub mod resolve;
pub mod schema;
pub mod sources;
pub mod store;

//! Long-term memory: the knowledge graph (indradb), its schema, ingest from
//! memory datasets, openCypher queries, renderers and exports.

pub mod cypher;
pub mod export;
pub mod extract;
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

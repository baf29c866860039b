//! [`FakeRecall`]: FAKE long-term memory, what a test says is known.

use crate::memory::recall::{MemoryRecall, RecallError, Recollection};
use std::collections::BTreeMap;

/// FAKE recall: the given recollections, by user name (any case).
#[derive(Debug, Clone, Default)]
pub struct FakeRecall {
    known: BTreeMap<String, Recollection>,
}

impl FakeRecall {
    pub fn new(known: impl IntoIterator<Item = Recollection>) -> Self {
        Self {
            known: known
                .into_iter()
                .map(|r| (r.user.to_lowercase(), r))
                .collect(),
        }
    }
}

impl MemoryRecall for FakeRecall {
    fn recall(&self, user: &str) -> Result<Option<Recollection>, RecallError> {
        Ok(self.known.get(&user.to_lowercase()).map(|r| Recollection {
            user: user.to_string(),
            ..r.clone()
        }))
    }
}

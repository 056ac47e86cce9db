//! Persistence: one versioned snapshot type for any network, MessagePack through rmp-serde with a checksum
//! trailer ([`crate::persist`]), validated on load (checksum, ids in range, lengths consistent, values
//! finite, parameters valid).

use serde::{Deserialize, Serialize};

use crate::error::SnapshotError;
use crate::network::Network;

/// The snapshot format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// The magic string at the head of every snapshot.
pub const MAGIC: &str = "som-core/network";

#[derive(Serialize)]
struct SnapshotRef<'a> {
    magic: &'a str,
    format_version: u32,
    network: &'a Network,
}

#[derive(Deserialize)]
struct Snapshot {
    #[allow(dead_code)]
    magic: String,
    #[allow(dead_code)]
    format_version: u32,
    network: Network,
}

impl Network {
    /// Encodes the network as a versioned MessagePack snapshot with a checksum trailer
    /// ([`crate::persist`]).
    pub fn to_snapshot(&self) -> Result<Vec<u8>, SnapshotError> {
        rmp_serde::to_vec_named(&SnapshotRef {
            magic: MAGIC,
            format_version: FORMAT_VERSION,
            network: self,
        })
        .map(crate::persist::seal)
        .map_err(|e| SnapshotError::Encode(e.to_string()))
    }

    /// Decodes and validates a snapshot.
    /// A snapshot without a checksum trailer (written before checksums) is still read.
    pub fn from_snapshot(bytes: &[u8]) -> Result<Self, SnapshotError> {
        let (document, _) = crate::persist::unseal(bytes)?;
        crate::persist::check_header(document, MAGIC, FORMAT_VERSION)?;
        let snap: Snapshot =
            rmp_serde::from_slice(document).map_err(|e| SnapshotError::Decode(e.to_string()))?;
        snap.network.params().check()?;
        snap.network.validate().map_err(SnapshotError::Invalid)?;
        Ok(snap.network)
    }
}

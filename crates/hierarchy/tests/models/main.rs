//! The hierarchy's integration tests, in one test binary: the pose-motion hierarchy (`hierarchy`), its model
//! selection (`select`) and the deep image hierarchy (`deep`).

mod deep;
mod hierarchy;
mod select;

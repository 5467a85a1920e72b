//! Show scenarios and show files: a scenario whose `[show]` names a storyboard or a
//! Skybrush zip ([`fly`]), designing and checking show files ([`files`]), and flown
//! shows read back from a run ([`flown`]).

pub mod files;
pub mod flown;
pub mod fly;

pub mod controlled;
pub mod game_world;

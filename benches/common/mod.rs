pub mod game_world;

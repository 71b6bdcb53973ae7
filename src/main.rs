//! The `gta1` command line: argument parsing and wiring only.

fn main() {
    println!("gta1 {}", env!("CARGO_PKG_VERSION"));
}

//! Rebuilds when the console's files change: `include_dir!` embeds web/
//! but cargo does not track added or removed files inside it on its own.

fn main() {
    println!("cargo:rerun-if-changed=../web");
}

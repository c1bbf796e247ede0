//! Keeps glibc's malloc from holding on to memory after heavy map work.
//!
//! glibc serves an allocation of 128 KiB or more with its own `mmap` and
//! gives it back when freed, but each such free raises that threshold to
//! the freed size (up to 32 MiB). After one 16 MB grid has come and gone,
//! grids, search buffers and answer bodies come from the per-thread arenas
//! instead, and what is freed there mostly stays: `bench_load` saw the
//! server's RSS stay 30 to 100 MB higher after a burst of worst-case
//! previews and plans. With the threshold fixed (which also stops it
//! moving) the same load leaves it 13 MB higher.
//!
//! Without `unsafe` code (`mallopt` is a C call) the only way to fix it is
//! the environment variable glibc reads at start, so the program starts
//! itself again once, in the same process (`exec`), with it set. Set
//! `MALLOC_MMAP_THRESHOLD_` yourself (any value) to choose otherwise. Other
//! C libraries take no notice of it, and they skip this.

/// The threshold: a buffer this size or larger goes straight back to the
/// system when freed.
const THRESHOLD_BYTES: &str = "1048576";
const VAR: &str = "MALLOC_MMAP_THRESHOLD_";

/// Returns only when the variable is set already, or the restart failed
/// (said on stderr; the program goes on as it is).
pub fn restart_with_fixed_mmap_threshold() {
    if !cfg!(all(target_os = "linux", target_env = "gnu")) || std::env::var_os(VAR).is_some() {
        return;
    }
    let Ok(exe) = std::env::current_exe() else {
        return;
    };
    use std::os::unix::process::CommandExt;
    let mut args = std::env::args_os();
    let mut cmd = std::process::Command::new(exe);
    if let Some(arg0) = args.next() {
        cmd.arg0(arg0);
    }
    let err = cmd.args(args).env(VAR, THRESHOLD_BYTES).exec();
    eprintln!("comeback: could not restart itself with {VAR} set ({err}); going on without it");
}

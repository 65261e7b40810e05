//! Writes the fuzz targets' seed corpora: `cargo run --release --example fuzz_seeds -- DIR`
//! (then `cargo +nightly fuzz run TARGET DIR/TARGET`; README, "Fuzzing").

fn main() -> std::process::ExitCode {
    let Some(dir) = std::env::args_os().nth(1) else {
        eprintln!("usage: fuzz_seeds DIR");
        return std::process::ExitCode::from(2);
    };
    match optiworld::fuzzing::write_seeds(std::path::Path::new(&dir)) {
        Ok(n) => {
            println!(
                "wrote {n} seeds under {}",
                std::path::Path::new(&dir).display()
            );
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(1)
        }
    }
}

use clap::Parser;

fn main() {
    let cli = facebake::cli::Cli::parse();
    if let Err(e) = facebake::cli::run(cli) {
        eprintln!("facebake: error: {e}");
        let mut source = std::error::Error::source(&e);
        while let Some(s) = source {
            eprintln!("  caused by: {s}");
            source = s.source();
        }
        std::process::exit(e.exit_code());
    }
}

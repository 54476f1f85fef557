use clap::Parser;

fn main() {
    let cli = facebake::cli::Cli::parse();
    if let Err(e) = facebake::cli::run(cli) {
        eprintln!("facebake: error: {e}");
        std::process::exit(e.exit_code());
    }
}

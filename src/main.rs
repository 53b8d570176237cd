use clap::Parser;

fn main() {
    let cli = platoon::cli::Cli::parse();
    std::process::exit(platoon::cli::main(cli));
}

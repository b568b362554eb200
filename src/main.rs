fn main() {
    std::process::exit(lmpgran::cli::main());
}

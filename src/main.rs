fn main() -> std::process::ExitCode {
    rodflow::cli::main()
}

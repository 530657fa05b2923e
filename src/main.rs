fn main() -> miette::Result<()> {
    rodflow::cli::main()
}

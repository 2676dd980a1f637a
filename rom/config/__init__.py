"""The configuration: the embedded default.toml, the section schema (`Section`)."""

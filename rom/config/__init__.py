"""The configuration, neutral ground for every package: the loader (rom.config.loader), the
section schema (rom.config.section.Section); each package declares its own section."""

from rom.config.loader import Config, default_config_text, load_config, split_assignments
from rom.config.section import Section
from rom.errors import ConfigError

__all__ = ["Config", "ConfigError", "Section", "default_config_text", "load_config",
           "split_assignments"]

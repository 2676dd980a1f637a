"""The design explorer (`poppet explore`)."""

"""What query time needs of a trained surrogate: the features, the estimators (deep ensemble,
GP) behind one protocol, the `Surrogate` that maps them to public columns, and the registry's
read side."""

"""The modeling core: parameters, expressions, the part and its operation registry, feature tree, program, training IR and signature."""

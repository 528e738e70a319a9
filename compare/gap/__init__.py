"""The sim-to-real diagnosis: curve features, the registry of unmodelled effects, the base models, the fit, the
ranking and the verdict; ``validate`` checks it on blind twins and on real records."""

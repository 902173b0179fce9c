"""The set builders: VCV sets, continua and McGurk sets, planned before anything renders."""

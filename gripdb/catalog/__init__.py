"""The measured-data catalogue: row schemas, table specifications, the versioned write path,
CSV import/export and the default data set."""

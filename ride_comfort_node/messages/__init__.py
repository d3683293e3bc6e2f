"""The one message registry: input types and their decoding (`registry`), decoding of recorded
CDR (`cdr`), and the names of every output topic (`topics`)."""

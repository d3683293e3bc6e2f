"""`ride-comfort fuzz`: bad inputs, damaged drive logs and hostile tables, counted."""

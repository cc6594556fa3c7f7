# Filled by the database component (SQLite).

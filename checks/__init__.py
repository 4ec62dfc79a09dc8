"""The claims of Moreau, Ishimoto, Gaffney & Walker (2021), as data, and their checks."""

"""A minimal sphbench backend (the worked example of the README's 'Adding a backend')."""

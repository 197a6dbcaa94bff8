"""The methods (one folder each: configuration + model) and the registry of all
controllers by name: :mod:`.registry`."""

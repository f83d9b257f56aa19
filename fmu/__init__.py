"""FMI-style components, one per law and for the plant, exportable as FMI co-simulation FMUs."""

"""Archive glue for the analyses: run files in, model/identification and model/diagnosis out."""

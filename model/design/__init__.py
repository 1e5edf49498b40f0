"""The design of the next campaign: runs that tell the diagnosis's rivals apart (issue 22;
docs/diagnosis.md, "The next campaign"). Pure model code: candidates as plain data in, a
proposal out; the campaign's limits and files are campaign/'s."""

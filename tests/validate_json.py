"""Validates JSON files against a schema of docs/schema/ (Debian's python3-jsonschema).

Usage: validate_json.py SCHEMA FILE...   Exits 1 naming the file and the path of the first
error of each file that does not conform, 0 when every one does.
"""
import json
import sys

import jsonschema


def main(schema_path, files):
    schema = json.load(open(schema_path))
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    validator = cls(schema)
    bad = 0
    for f in files:
        errors = sorted(validator.iter_errors(json.load(open(f))), key=lambda e: list(e.path))
        for e in errors[:3]:
            where = "/".join(str(p) for p in e.absolute_path) or "(top)"
            print(f"{f}: {where}: {e.message}")
        bad += bool(errors)
        if not errors:
            print(f"{f}: conforms to {schema.get('$id')}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))

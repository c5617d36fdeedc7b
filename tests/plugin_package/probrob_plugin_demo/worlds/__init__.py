"""World files of probrob-plugin-demo (entry point ``probrob.worlds``): every ``*.toml`` here."""

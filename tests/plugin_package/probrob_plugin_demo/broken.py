"""A deliberately broken plug-in module: importing it fails (tests of probrob's error line)."""

raise ImportError("probrob_plugin_demo.broken needs the package 'not_installed_anywhere'")

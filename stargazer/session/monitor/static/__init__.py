"""Static files of the web camera monitor (index.html, monitor.js, monitor.css), shipped as package data."""

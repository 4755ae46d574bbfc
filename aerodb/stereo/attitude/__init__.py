"""attitude"""

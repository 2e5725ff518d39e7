<?xml version="1.0"?>
<!-- cppcheck platform of the TMS320C28x (cl2000, COFF ABI, large memory model; SPRU514):
     a "byte" (char) is 16 bit; sizes are in 16-bit chars. -->
<platform>
  <char_bit>16</char_bit>
  <default-sign>signed</default-sign>
  <sizeof>
    <bool>1</bool>
    <short>1</short>
    <int>1</int>
    <long>2</long>
    <long-long>4</long-long>
    <float>2</float>
    <double>2</double>
    <long-double>4</long-double>
    <pointer>2</pointer>
    <size_t>2</size_t>
    <wchar_t>1</wchar_t>
  </sizeof>
</platform>
